// Image-based lighting from an equirectangular environment (normalkit.environment prepares it once):
// diffuse from its irradiance in 9 spherical-harmonic coefficients (Ramamoorthi & Hanrahan), specular
// from a chain of GGX-prefiltered maps (roughness = lod / max_lod) and the split-sum BRDF table (Karis).
uniform sampler2D u_env_specular;  // level k holds roughness k / u_env_max_lod
uniform vec3 u_env_sh[9];          // irradiance / pi, ready to dot with the SH basis
uniform float u_env_max_lod;
uniform float u_env_intensity;

// Equirectangular lookup: +Y up, u = 0.5 at -Z, growing toward +X; v = 0 at the zenith. atan and acos by
// polynomials (errors below 2.1e-4 and 7e-5 rad, under a hundredth of a texel of the 256 x 128 level 0): on
// llvmpipe the library versions cost about a tenth of the environment's share of a frame.
float atan_fast(float y, float x) {
    float ax = abs(x), ay = abs(y);
    float a = min(ax, ay) / max(max(ax, ay), 1e-30);
    float s = a * a;
    float r = ((((-0.0464964749 * s + 0.15931422) * s - 0.327622764) * s) * a + a);
    r = ay > ax ? 0.5 * PI - r : r;
    r = x < 0.0 ? PI - r : r;
    return y < 0.0 ? -r : r;
}

float acos_fast(float x) {  // Abramowitz & Stegun 4.4.45
    float ax = min(abs(x), 1.0);
    float r = sqrt(1.0 - ax) * (((-0.0187293 * ax + 0.0742610) * ax - 0.2121144) * ax + 1.5707288);
    return x < 0.0 ? PI - r : r;
}

vec2 equirect_uv(vec3 d) {
    return vec2(0.5 + atan_fast(d.x, -d.z) * (0.5 / PI), acos_fast(d.y) / PI);
}

vec3 sh_irradiance(vec3 n) {
    return u_env_sh[0] * 0.282095
         + u_env_sh[1] * (0.488603 * n.y) + u_env_sh[2] * (0.488603 * n.z) + u_env_sh[3] * (0.488603 * n.x)
         + u_env_sh[4] * (1.092548 * n.x * n.y) + u_env_sh[5] * (1.092548 * n.y * n.z)
         + u_env_sh[6] * (0.315392 * (3.0 * n.z * n.z - 1.0)) + u_env_sh[7] * (1.092548 * n.x * n.z)
         + u_env_sh[8] * (0.546274 * (n.x * n.x - n.y * n.y));
}

// The environment's light on the surface, lobes apart: what the specular lobe reflects (f0 A + B of the
// prefiltered radiance) is not available to the diffuse one, so white in a white furnace stays <= 1.
void brdf_ibl(Surface s, vec3 n, vec3 v, float occlusion, inout vec3 diffuse, inout vec3 specular) {
    float nv = clamp(dot(n, v), 1e-4, 1.0);
    vec2 ab = texture(u_brdf_lut, vec2(nv, s.roughness)).rg;
    vec3 k_s = s.f0 * ab.x + ab.y;
    vec3 r = reflect(-v, n);
    vec3 prefiltered = textureLod(u_env_specular, equirect_uv(r), s.roughness * u_env_max_lod).rgb;
    float k = u_env_intensity * occlusion;
    specular += k * prefiltered * k_s;
    float k_d = 1.0 - (s.f0_dielectric * ab.x + ab.y);
    diffuse += k * s.c_diff * max(sh_irradiance(n), 0.0) * k_d;
}
