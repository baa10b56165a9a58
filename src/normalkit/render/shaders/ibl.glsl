// Image-based lighting from an equirectangular environment (normalkit.environment prepares it once):
// diffuse from its irradiance in 9 spherical-harmonic coefficients (Ramamoorthi & Hanrahan), specular
// from a chain of GGX-prefiltered maps (roughness = lod / max_lod) and the split-sum BRDF table (Karis).
uniform sampler2D u_env_specular;  // level k holds roughness k / u_env_max_lod
uniform sampler2D u_brdf_lut;      // (n.v, roughness) -> (A, B): the specular albedo is f0 * A + B
uniform vec3 u_env_sh[9];          // irradiance / pi, ready to dot with the SH basis
uniform float u_env_max_lod;
uniform float u_env_intensity;

// Equirectangular lookup: +Y up, u = 0.5 at -Z, growing toward +X; v = 0 at the zenith.
vec2 equirect_uv(vec3 d) {
    return vec2(0.5 + atan(d.x, -d.z) * (0.5 / PI), acos(clamp(d.y, -1.0, 1.0)) / PI);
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
