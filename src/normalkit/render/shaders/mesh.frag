// The lecture's pixel stage: sample the map, unpack rgb * 2 - 1, build the TBN frame, light as before.
// Defines: HAS_NORMAL_MAP, HAS_BASE_COLOR_MAP, FRAME_ORTHONORMAL, DOUBLE_SIDED,
//          SHADING_FLAT | SHADING_VERTEX | SHADING_WORLD_SPACE (default: normal-mapped),
//          AOV_NORMAL | AOV_TANGENT | AOV_BITANGENT | AOV_UV | AOV_NORMAL_MAP | AOV_INTERP_NORMAL | AOV_INTERP_TANGENT,
//          AOV_AS_COLOR (an AOV shown on screen: v * 0.5 + 0.5, as the studio's debug views do)
#version 330 core

#include "color.glsl"
#include "frame.glsl"
#include "lighting.glsl"

in vec3 v_world_position;
in vec3 v_normal;
in vec4 v_tangent;
in vec2 v_uv;

uniform vec3 u_eye;
uniform vec4 u_base_color;            // linear factor
uniform sampler2D u_base_color_map;   // sRGB texture: sampled as linear
uniform mat3 u_base_color_uv;         // KHR_texture_transform
uniform sampler2D u_normal_map;       // linear data
uniform mat3 u_normal_uv;
uniform float u_normal_scale;         // glTF normalTexture.scale: multiplies m.x and m.y
uniform float u_normal_y_sign;        // -1 for a DirectX (Y-) map
uniform float u_handedness_use;       // 1; 0 ignores w (a teaching switch: shows what goes wrong)

out vec4 frag;

vec3 unpack_normal_sample(vec2 uv) {
    vec3 m = texture(u_normal_map, (u_normal_uv * vec3(uv, 1.0)).xy).rgb * 2.0 - 1.0;
    m.y *= u_normal_y_sign;
    m.xy *= u_normal_scale;
    return m;
}

void main() {
    vec3 vN = v_normal;
    vec4 vT = vec4(v_tangent.xyz, mix(1.0, v_tangent.w, u_handedness_use));
    float side = 1.0;
#ifdef DOUBLE_SIDED
    side = gl_FrontFacing ? 1.0 : -1.0;  // back faces: T, B and N all flip
#endif
    Frame f = tangent_frame(vN, vT);
    f.t *= side;
    f.b *= side;
    f.n *= side;
    vec3 m = vec3(0.0, 0.0, 1.0);
#ifdef HAS_NORMAL_MAP
    m = unpack_normal_sample(v_uv);
#endif

#if defined(SHADING_FLAT)
    vec3 n = normalize(cross(dFdx(v_world_position), dFdy(v_world_position)));
    n *= sign(dot(n, f.n) + 1e-20);
#elif defined(SHADING_VERTEX)
    vec3 n = normalize(f.n);
#elif defined(SHADING_WORLD_SPACE)
    vec3 n = normalize(m);  // the wrong way: the map read as if it held world-space normals
#else
    vec3 n = perturbed_normal(f, m);
#endif

#if defined(AOV_NORMAL)
    frag = vec4(n, 1.0);
#elif defined(AOV_TANGENT)
    frag = vec4(normalize(f.t), 1.0);
#elif defined(AOV_BITANGENT)
    frag = vec4(normalize(f.b), 1.0);
#elif defined(AOV_UV)
    frag = vec4(v_uv, 0.0, 1.0);
#elif defined(AOV_NORMAL_MAP)
    frag = vec4(m, 1.0);
#elif defined(AOV_INTERP_NORMAL)
    frag = vec4(v_normal * side, 1.0);
#elif defined(AOV_INTERP_TANGENT)
    frag = vec4(v_tangent.xyz * side, v_tangent.w);
#else
    vec3 albedo = u_base_color.rgb;
#ifdef HAS_BASE_COLOR_MAP
    albedo *= texture(u_base_color_map, (u_base_color_uv * vec3(v_uv, 1.0)).xy).rgb;
#endif
    frag = vec4(linear_to_srgb(shade(n, v_world_position, u_eye, albedo)), 1.0);
#endif
#if defined(AOV_AS_COLOR)
    frag = vec4(frag.rgb * 0.5 + 0.5, 1.0);
#endif
}
