// Punctual lights, KHR_lights_punctual's three kinds, shared by both lighting paths.
// u_light_position[i].w: 0 directional (xyz points *toward* the light), 1 point, 2 spot (xyz is the position).
// u_light_params[i] = (1 / range or 0 for no range, spot angle scale, spot angle offset, unused): the
// spot falloff is KHR_lights_punctual's: t = saturate(cos_angle * scale + offset), attenuation t * t.
#define MAX_LIGHTS 8
uniform int u_light_count;
uniform vec4 u_light_position[MAX_LIGHTS];
uniform vec3 u_light_direction[MAX_LIGHTS];  // spot: the way it shines
uniform vec4 u_light_params[MAX_LIGHTS];
uniform vec3 u_light_color[MAX_LIGHTS];      // linear colour times intensity (lux or candela in the PBR path)

// The direction toward light i from p (returned) and what arrives there (radiance: colour x intensity x falloff).
vec3 incident_light(int i, vec3 p, out vec3 radiance) {
    vec4 lp = u_light_position[i];
    radiance = u_light_color[i];
    if (lp.w < 0.5) {
        return normalize(lp.xyz);
    }
    vec3 d = lp.xyz - p;
    float d2 = max(dot(d, d), 1e-8);
    vec3 l = d * inversesqrt(d2);
    radiance /= d2;  // inverse-square falloff
    float inv_range = u_light_params[i].x;
    if (inv_range > 0.0) {  // KHR_lights_punctual's recommended window: saturate(1 - (d / range)^4)
        float q = d2 * inv_range * inv_range;
        radiance *= clamp(1.0 - q * q, 0.0, 1.0);
    }
    if (lp.w > 1.5) {
        float t = clamp(dot(u_light_direction[i], -l) * u_light_params[i].y + u_light_params[i].z, 0.0, 1.0);
        radiance *= t * t;
    }
    return l;
}
