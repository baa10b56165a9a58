// glTF 2.0 metallic-roughness, as the specification's Appendix B states it (normalkit.pbr is the NumPy twin):
//   f = mix(dielectric, metal, metallic)
//   dielectric = fresnel_mix(F(0.04), Lambert(base), GGX),  metal = F(base) * GGX
//   GGX = D(alpha) * V(alpha) with alpha = roughness^2: Trowbridge-Reitz D, Smith height-correlated V
//   F(f0) = f0 + (1 - f0) (1 - |v.h|)^5   (Schlick)
// One departure, shared with three.js and Filament: roughness is at least MIN_ROUGHNESS, so that a
// punctual light on a perfect mirror still shows a highlight (at alpha = 0, D is a Dirac pulse).
#define PI 3.141592653589793
#define MIN_ROUGHNESS 0.045

struct Surface {
    vec3 c_diff;      // base colour x (1 - metallic): what the diffuse lobe reflects
    vec3 f0;          // mix(0.04, base colour, metallic): the specular colour at normal incidence
    float f0_dielectric;  // 0.04: the Fresnel that the diffuse lobe loses to the coat
    float roughness;  // perceptual, clamped to [MIN_ROUGHNESS, 1]
    float alpha;      // roughness^2
};

Surface make_surface(vec3 base, float metallic, float roughness) {
    Surface s;
    s.c_diff = base * (1.0 - metallic);
    s.f0 = mix(vec3(0.04), base, metallic);
    s.f0_dielectric = 0.04;
    s.roughness = clamp(roughness, MIN_ROUGHNESS, 1.0);
    s.alpha = s.roughness * s.roughness;
    return s;
}

float d_ggx(float alpha, float nh) {
    float a2 = alpha * alpha;
    float f = nh * nh * (a2 - 1.0) + 1.0;
    return a2 / (PI * f * f);
}

float v_smith_ggx_correlated(float alpha, float nl, float nv) {
    float a2 = alpha * alpha;
    float gv = nl * sqrt(nv * nv * (1.0 - a2) + a2);
    float gl = nv * sqrt(nl * nl * (1.0 - a2) + a2);
    return 0.5 / max(gv + gl, 1e-7);
}

vec3 f_schlick(vec3 f0, float vh) {
    float x = clamp(1.0 - vh, 0.0, 1.0);
    float x2 = x * x;
    return f0 + (1.0 - f0) * (x2 * x2 * x);
}

#if defined(HAS_ENVIRONMENT) || defined(ENERGY_COMPENSATION)
uniform sampler2D u_brdf_lut;      // (n.v, roughness) -> (A, B): the specular albedo is f0 * A + B
#endif

// ENERGY_COMPENSATION (an option, not glTF's model): the energy a single-scattering GGX lobe loses to light
// that scatters more than once between microfacets, given back as Fdez-Aguera 2019 / Turquin 2019 and Filament
// do: the specular lobe times 1 + f0 (1 / E - 1), E = A + B the directional albedo of a white metal from the
// split-sum table. A white metal in a white furnace then reads 1 at every roughness (0.31 at roughness 1 without).
vec3 energy_compensation(Surface s, float nv) {
#ifdef ENERGY_COMPENSATION
    vec2 ab = texture(u_brdf_lut, vec2(clamp(nv, 1e-4, 1.0), s.roughness)).rg;
    return 1.0 + s.f0 * (1.0 / max(ab.x + ab.y, 1e-4) - 1.0);
#else
    return vec3(1.0);
#endif
}

// SPECULAR_AA (an option, not glTF's model): geometric specular anti-aliasing as three.js ships it
// (lights_physical_fragment): the roughness grows by the largest change, between neighbouring pixels, of the
// interpolated normal before the map, in view space, so a highlight on a curvature finer than a pixel widens
// instead of flickering. geometric_normal is unit and in world space.
#ifdef SPECULAR_AA
uniform mat3 u_view_rotation;  // world -> view
#endif
float specular_aa(float roughness, vec3 geometric_normal) {
#ifdef SPECULAR_AA
    vec3 n = u_view_rotation * geometric_normal;
    vec3 d = max(abs(dFdx(n)), abs(dFdy(n)));
    return min(max(roughness, MIN_ROUGHNESS) + max(max(d.x, d.y), d.z), 1.0);
#else
    return roughness;
#endif
}

// One light's contribution (radiance x BRDF x n.l), the two lobes apart.
void brdf_direct(Surface s, vec3 n, vec3 v, vec3 l, vec3 radiance, inout vec3 diffuse, inout vec3 specular) {
    float nl = clamp(dot(n, l), 0.0, 1.0);
    if (nl <= 0.0) return;
    float nv = clamp(dot(n, v), 0.0, 1.0);
    vec3 h = normalize(l + v);
    float nh = clamp(dot(n, h), 0.0, 1.0);
    float vh = clamp(dot(v, h), 0.0, 1.0);
    vec3 irradiance = radiance * nl;
    specular += irradiance * f_schlick(s.f0, vh) * (d_ggx(s.alpha, nh) * v_smith_ggx_correlated(s.alpha, nl, nv));
    float fd = f_schlick(vec3(s.f0_dielectric), vh).x;
    diffuse += irradiance * s.c_diff * ((1.0 - fd) / PI);
}
