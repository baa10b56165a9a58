// Exposure and tone mapping, then sRGB. TONEMAP_NEUTRAL: Khronos PBR Neutral (as three.js's
// NeutralToneMapping); TONEMAP_ACES: three.js's ACESFilmicToneMapping (Hill's fit, exposure / 0.6);
// neither: linear, clipped at 1.
uniform float u_exposure;  // 2^EV

vec3 tonemap_neutral(vec3 c) {
    const float start = 0.8 - 0.04;
    const float desaturation = 0.15;
    float x = min(c.r, min(c.g, c.b));
    float offset = x < 0.08 ? x - 6.25 * x * x : 0.04;
    c -= offset;
    float peak = max(c.r, max(c.g, c.b));
    if (peak < start) return c;
    float d = 1.0 - start;
    float new_peak = 1.0 - d * d / (peak + d - start);
    c *= new_peak / peak;
    float g = 1.0 - 1.0 / (desaturation * (peak - new_peak) + 1.0);
    return mix(c, vec3(new_peak), g);
}

vec3 tonemap_aces(vec3 c) {
    const mat3 to_ap1 = mat3(vec3(0.59719, 0.07600, 0.02840), vec3(0.35458, 0.90834, 0.13383),
                             vec3(0.04823, 0.01566, 0.83777));
    const mat3 from_ap1 = mat3(vec3(1.60475, -0.10208, -0.00327), vec3(-0.53108, 1.10813, -0.07276),
                               vec3(-0.07367, -0.00605, 1.07602));
    c = to_ap1 * (c / 0.6);
    vec3 a = c * (c + 0.0245786) - 0.000090537;
    vec3 b = c * (0.983729 * c + 0.4329510) + 0.238081;
    return clamp(from_ap1 * (a / b), 0.0, 1.0);
}

vec3 tonemap(vec3 c) {
    c *= u_exposure;
#if defined(TONEMAP_NEUTRAL)
    c = tonemap_neutral(c);
#elif defined(TONEMAP_ACES)
    c = tonemap_aces(c);
#endif
    return c;
}
