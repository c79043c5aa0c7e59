// The results buffer of the sampling shaders (GLSL and driver alike, so that both pay the same
// for their stores). The including shader defines RESULTS_BINDING and, for grid tiles,
// TILE_X (even).
//   OUT_UNORM8: packed RGBA8 (packUnorm4x8); tiles store pixel pairs as one 64-bit word:
//               lavapipe stores per lane and per component, so a pair costs what one pixel does.
//               Without shaderInt64 (INT64 0, common/int64.glsl) a pair is two 32-bit stores,
//               low word (the even pixel) first: the same bytes.
//   otherwise:  one linear RGBA f32 per sample.
#include "common/int64.glsl"
#if INT64
#extension GL_ARB_gpu_shader_int64 : require
#endif

#ifdef OUT_UNORM8
#if defined(GRID_TILES) && INT64
layout(set = 0, binding = RESULTS_BINDING, std430) buffer Results { uint64_t results[]; };
#else
layout(set = 0, binding = RESULTS_BINDING, std430) buffer Results { uint results[]; };
#endif
#else
layout(set = 0, binding = RESULTS_BINDING, std430) buffer Results { vec4 results[]; };
#endif

#ifndef GRID_TILES
// Result i.
void store_result(uint i, vec4 v) {
#ifdef OUT_UNORM8
    results[i] = packUnorm4x8(v);
#else
    results[i] = v;
#endif
}
#else
// One tile row: results i .. i + TILE_X - 1 (i even).
void store_tile_row(uint i, vec4 v[TILE_X]) {
    [[unroll]] for (uint c = 0u; c < uint(TILE_X); c += 2u) {
#if defined(OUT_UNORM8) && INT64
        results[(i + c) >> 1u] = packUint2x32(uvec2(packUnorm4x8(v[c]), packUnorm4x8(v[c + 1u])));
#elif defined(OUT_UNORM8)
        results[i + c] = packUnorm4x8(v[c]);
        results[i + c + 1u] = packUnorm4x8(v[c + 1u]);
#else
        results[i + c] = v[c];
        results[i + c + 1u] = v[c + 1u];
#endif
    }
}
#endif
