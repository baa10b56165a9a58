// Punctual lights, KHR_lights_punctual's three kinds, shared by both lighting paths.
// u_light_position[i].w: 0 directional (xyz points *toward* the light), 1 point, 2 spot (xyz is the position).
// u_light_params[i] = (1 / range or 0 for no range, spot angle scale, spot angle offset, unused): the
// spot falloff is KHR_lights_punctual's: t = saturate(cos_angle * scale + offset), attenuation t * t.
#define MAX_LIGHTS 8
uniform int u_light_count;
// FOR_EACH_LIGHT(F) writes F(i) for every light. With LIGHTS_0 .. LIGHTS_8 (the studio's WebGL2 view sets the
// one it has) the calls are written out, i a constant: a software rasteriser (SwiftShader) does not unroll even a
// constant-bound loop and pays for it on every pixel (15 ms of a 1280x720 frame). Otherwise a loop to
// u_light_count, as the desktop renderer draws.
#if defined(LIGHTS_0)
#define FOR_EACH_LIGHT(F)
#elif defined(LIGHTS_1)
#define FOR_EACH_LIGHT(F) F(0)
#elif defined(LIGHTS_2)
#define FOR_EACH_LIGHT(F) F(0) F(1)
#elif defined(LIGHTS_3)
#define FOR_EACH_LIGHT(F) F(0) F(1) F(2)
#elif defined(LIGHTS_4)
#define FOR_EACH_LIGHT(F) F(0) F(1) F(2) F(3)
#elif defined(LIGHTS_5)
#define FOR_EACH_LIGHT(F) F(0) F(1) F(2) F(3) F(4)
#elif defined(LIGHTS_6)
#define FOR_EACH_LIGHT(F) F(0) F(1) F(2) F(3) F(4) F(5)
#elif defined(LIGHTS_7)
#define FOR_EACH_LIGHT(F) F(0) F(1) F(2) F(3) F(4) F(5) F(6)
#elif defined(LIGHTS_8)
#define FOR_EACH_LIGHT(F) F(0) F(1) F(2) F(3) F(4) F(5) F(6) F(7)
#else
#define FOR_EACH_LIGHT(F) for (int light_ = 0; light_ < u_light_count; ++light_) { F(light_) }
#endif
uniform vec4 u_light_position[MAX_LIGHTS];
uniform vec3 u_light_direction[MAX_LIGHTS];  // spot: the way it shines
uniform vec4 u_light_params[MAX_LIGHTS];
uniform vec3 u_light_color[MAX_LIGHTS];      // linear colour times intensity (lux or candela in the PBR path)

// The direction toward light i from p (returned) and what arrives there (radiance: colour x intensity x falloff).
#ifdef LIGHTS_DIRECTIONAL
// Every light directional (the studio's WebGL2 view says so): the point and spot code compiled out, which a
// software rasteriser otherwise pays for on every pixel.
vec3 incident_light(int i, vec3 p, out vec3 radiance) {
    radiance = u_light_color[i];
    return normalize(u_light_position[i].xyz);
}
#else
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
#endif
