#version 330 core
// shadelab shadow maps, depth pass: depth only (the map has no colour attachment).
void main() {
}
