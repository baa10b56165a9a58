// The lecture's lighting: ambient + punctual lights, Lambert diffuse and Blinn-Phong specular: the same
// equations with or without a normal map (normalkit.shading.blinn_phong is the NumPy twin).
#include "lights.glsl"
uniform vec3 u_ambient;
uniform float u_specular;
uniform float u_shininess;

// One light's share: Lambert diffuse and Blinn-Phong specular.
void phong_light(int i, vec3 n, vec3 p, vec3 v, vec3 albedo, inout vec3 diffuse, inout vec3 specular) {
    vec3 radiance;
    vec3 l = incident_light(i, p, radiance);
    float ndl = max(dot(n, l), 0.0);
    vec3 h = normalize(l + v);
    float spec = ndl > 0.0 ? u_specular * pow(max(dot(n, h), 0.0), u_shininess) : 0.0;
    diffuse += radiance * albedo * ndl;
    specular += radiance * spec;
}

// The two lobes apart (the diffuse and specular AOVs); ambient (times occlusion) goes with the diffuse one.
void shade_phong(vec3 n, vec3 p, vec3 eye, vec3 albedo, float occlusion, out vec3 diffuse, out vec3 specular) {
    vec3 v = normalize(eye - p);
    diffuse = u_ambient * albedo * occlusion;
    specular = vec3(0.0);
#define PHONG_LIGHT(i) phong_light(i, n, p, v, albedo, diffuse, specular);
    FOR_EACH_LIGHT(PHONG_LIGHT)
}
