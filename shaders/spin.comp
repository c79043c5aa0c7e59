// Burns `steps` xorshift steps per invocation (non-linear, so the compiler cannot fold the loop):
// with many workgroups, a dispatch that outlasts a short fence timeout, for testing that a hung
// dispatch becomes an error (tests/timeout.rs). llvmpipe ends any loop after 65535 iterations, so
// the length comes from the number of invocations, not from one long loop.
#version 460
layout(local_size_x = 64) in;
layout(push_constant) uniform Params { uint steps; } p;
layout(set = 0, binding = 0) buffer Out { uint value[]; } out_value;
void main() {
    uint acc = gl_GlobalInvocationID.x;
    for (uint i = 0u; i < p.steps; i++) {
        acc ^= acc << 13u;
        acc ^= acc >> 17u;
        acc ^= acc << 5u;
        acc += i;
    }
    out_value.value[gl_GlobalInvocationID.x & 15u] = acc;
}
