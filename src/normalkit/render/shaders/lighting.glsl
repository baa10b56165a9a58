// Ambient + directional and point lights, Lambert diffuse and Blinn-Phong specular: the same
// equations with or without a normal map (normalkit.shading.blinn_phong is the NumPy twin).
#define MAX_LIGHTS 8
uniform int u_light_count;
uniform vec4 u_light_position[MAX_LIGHTS];  // w = 0: direction *toward* the light; w = 1: a point
uniform vec3 u_light_color[MAX_LIGHTS];     // linear, times intensity
uniform vec3 u_ambient;
uniform float u_specular;
uniform float u_shininess;

vec3 shade(vec3 n, vec3 p, vec3 eye, vec3 albedo) {
    vec3 v = normalize(eye - p);
    vec3 color = u_ambient * albedo;
    for (int i = 0; i < u_light_count; ++i) {
        vec3 l = u_light_position[i].xyz;
        vec3 radiance = u_light_color[i];
        if (u_light_position[i].w > 0.5) {
            vec3 d = l - p;
            float d2 = max(dot(d, d), 1e-8);
            l = d * inversesqrt(d2);
            radiance /= d2;  // inverse-square falloff
        } else {
            l = normalize(l);
        }
        float ndl = max(dot(n, l), 0.0);
        vec3 h = normalize(l + v);
        float spec = ndl > 0.0 ? u_specular * pow(max(dot(n, h), 0.0), u_shininess) : 0.0;
        color += radiance * (albedo * ndl + spec);
    }
    return color;
}
