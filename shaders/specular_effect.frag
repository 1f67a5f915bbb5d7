#version 330 core
// shadelab SpecularEffect, fragment stage: the HLSL ports share one (chunks/hlsl_fragment.glsl).
#include "chunks/hlsl_fragment.glsl"
