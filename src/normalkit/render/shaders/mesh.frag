// The lecture's pixel stage: sample the map, unpack rgb * 2 - 1, build the TBN frame, light as before.
// Lighting: Blinn-Phong (the lecture's, lighting.glsl) or, with LIGHTING_PBR, glTF's metallic-roughness
// (brdf.glsl; HAS_ENVIRONMENT adds image-based light, ibl.glsl). Both read the same material.
// Defines: HAS_NORMAL_MAP, HAS_BASE_COLOR_MAP, HAS_METALLIC_ROUGHNESS_MAP, HAS_OCCLUSION_MAP, HAS_EMISSIVE_MAP,
//          HAS_VERTEX_COLOR, HAS_UV1 (a texture reads TEXCOORD_1), SHARED_UV (one set and transform for all), ALPHA_MASK, ALPHA_BLEND, FRAME_ORTHONORMAL, DOUBLE_SIDED,
//          LIGHTING_PBR, HAS_ENVIRONMENT, ENERGY_COMPENSATION, SPECULAR_AA, LIGHTS_0..8, LIGHTS_DIRECTIONAL, TONEMAP_NEUTRAL | TONEMAP_ACES, OUTPUT_LINEAR (float radiance out),
//          NORMALS_FLAT | NORMALS_VERTEX | NORMALS_WORLD_SPACE (default: normal-mapped),
//          AOV_NORMAL | AOV_TANGENT | AOV_BITANGENT | AOV_UV | AOV_NORMAL_MAP | AOV_INTERP_NORMAL | AOV_INTERP_TANGENT
//          | AOV_DIFFUSE | AOV_SPECULAR (linear radiance of one lobe),
//          AOV_AS_COLOR (an AOV shown on screen: v * 0.5 + 0.5, as the studio's debug views do)
#version 330 core

#include "color.glsl"
#include "frame.glsl"
#include "lighting.glsl"
#include "brdf.glsl"
#ifdef HAS_ENVIRONMENT
#include "ibl.glsl"
#endif
#include "tonemap.glsl"

in vec3 v_world_position;
in vec3 v_normal;
in vec4 v_tangent;
#if !defined(SHARED_UV) || defined(AOV_UV)
in vec2 v_uv;
#endif
#ifdef SHARED_UV
in vec2 v_shared_uv;  // every texture's UV, transformed per vertex (mesh.vert)
#endif
#ifdef HAS_UV1
in vec2 v_uv1;    // only where a texture reads TEXCOORD_1 (each varying costs a software rasteriser)
#endif
#ifdef HAS_VERTEX_COLOR
in vec4 v_color;
#endif

uniform vec3 u_eye;
uniform vec4 u_base_color;            // linear factor
uniform sampler2D u_base_color_map;   // sRGB texture: sampled as linear
uniform mat3 u_base_color_uv;         // KHR_texture_transform
uniform int u_base_color_set;         // TEXCOORD_0 or _1
uniform sampler2D u_normal_map;       // linear data
uniform mat3 u_normal_uv;
uniform int u_normal_set;
uniform float u_normal_scale;         // glTF normalTexture.scale: multiplies m.x and m.y
uniform float u_normal_y_sign;        // -1 for a DirectX (Y-) map
uniform float u_handedness_use;       // 1; 0 ignores w (a teaching switch: shows what goes wrong)
uniform float u_metallic;
uniform float u_roughness;
uniform sampler2D u_metallic_roughness_map;  // linear: G roughness, B metalness
uniform mat3 u_metallic_roughness_uv;
uniform int u_metallic_roughness_set;
uniform sampler2D u_occlusion_map;    // linear: R
uniform mat3 u_occlusion_uv;
uniform int u_occlusion_set;
uniform float u_occlusion_strength;
uniform vec3 u_emissive;              // factor x KHR_materials_emissive_strength, linear
uniform sampler2D u_emissive_map;     // sRGB
uniform mat3 u_emissive_uv;
uniform int u_emissive_set;
uniform float u_alpha_cutoff;

out vec4 frag;

vec2 texcoord(int set, mat3 transform) {
#if defined(SHARED_UV)
    return v_shared_uv;
#elif defined(HAS_UV1)
    return (transform * vec3(set == 1 ? v_uv1 : v_uv, 1.0)).xy;
#else
    return (transform * vec3(v_uv, 1.0)).xy;
#endif
}

vec3 unpack_normal_sample() {
    vec3 m = texture(u_normal_map, texcoord(u_normal_set, u_normal_uv)).rgb * 2.0 - 1.0;
    m.y *= u_normal_y_sign;
    m.xy *= u_normal_scale;
    return m;
}

void main() {
    vec4 base = u_base_color;
#ifdef HAS_BASE_COLOR_MAP
    base *= texture(u_base_color_map, texcoord(u_base_color_set, u_base_color_uv));
#endif
#ifdef HAS_VERTEX_COLOR
    base *= v_color;
#endif
#ifdef ALPHA_MASK
    if (base.a < u_alpha_cutoff) discard;
#endif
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
    m = unpack_normal_sample();
#endif

#if defined(NORMALS_FLAT)
    vec3 n = normalize(cross(dFdx(v_world_position), dFdy(v_world_position)));
    n *= sign(dot(n, f.n) + 1e-20);
#elif defined(NORMALS_VERTEX)
    vec3 n = normalize(f.n);
#elif defined(NORMALS_WORLD_SPACE)
    vec3 n = normalize(m);  // the wrong way: the map read as if it held world-space normals
#else
    vec3 n = perturbed_normal(f, m);
#endif

    float occlusion = 1.0;
#ifdef HAS_OCCLUSION_MAP
    occlusion = 1.0 + u_occlusion_strength * (texture(u_occlusion_map, texcoord(u_occlusion_set, u_occlusion_uv)).r
                                              - 1.0);
#endif
    vec3 emission = u_emissive;
#ifdef HAS_EMISSIVE_MAP
    emission *= texture(u_emissive_map, texcoord(u_emissive_set, u_emissive_uv)).rgb;
#endif
    vec3 diffuse = vec3(0.0);
    vec3 specular = vec3(0.0);
#ifdef LIGHTING_PBR
    float metallic = u_metallic;
    float roughness = u_roughness;
#ifdef HAS_METALLIC_ROUGHNESS_MAP
    vec4 mr = texture(u_metallic_roughness_map, texcoord(u_metallic_roughness_set, u_metallic_roughness_uv));
    roughness *= mr.g;
    metallic *= mr.b;
#endif
    roughness = specular_aa(roughness, normalize(f.n));  // unchanged unless SPECULAR_AA
    Surface s = make_surface(base.rgb, clamp(metallic, 0.0, 1.0), roughness);
    vec3 v = normalize(u_eye - v_world_position);
#define PBR_LIGHT(i) { vec3 radiance; vec3 l = incident_light(i, v_world_position, radiance); \
                     brdf_direct(s, n, v, l, radiance, diffuse, specular); }
    FOR_EACH_LIGHT(PBR_LIGHT)
#ifdef HAS_ENVIRONMENT
    brdf_ibl(s, n, v, occlusion, diffuse, specular);
#endif
    specular *= energy_compensation(s, dot(n, v));  // 1 unless ENERGY_COMPENSATION
#else
    shade_phong(n, v_world_position, u_eye, base.rgb, occlusion, diffuse, specular);
#endif
    float alpha = 1.0;
#ifdef ALPHA_BLEND
    alpha = base.a;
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
#elif defined(AOV_DIFFUSE)
    frag = vec4(diffuse, 1.0);
#elif defined(AOV_SPECULAR)
    frag = vec4(specular, 1.0);
#elif defined(OUTPUT_LINEAR)
    frag = vec4((diffuse + specular + emission) * u_exposure, alpha);
#else
    frag = vec4(linear_to_srgb(tonemap(diffuse + specular + emission)), alpha);
#endif
#if defined(AOV_AS_COLOR)
    frag = vec4(frag.rgb * 0.5 + 0.5, 1.0);
#endif
}
