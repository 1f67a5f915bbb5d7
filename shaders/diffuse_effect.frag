#version 330 core
// shadelab DiffuseEffect, fragment stage: the HLSL ports share one (chunks/hlsl_fragment.glsl).
#include "chunks/hlsl_fragment.glsl"
