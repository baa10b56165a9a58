// The lecture's vertex stage: normals by the world inverse-transpose, tangents by the world matrix, each then
// normalised, so a node's scale does not weigh the normal map (the inverse-transpose gives N a length of 1/s and
// the matrix gives T a length of s). MikkTSpace's "do not normalise" is about the interpolated vectors in the
// pixel stage, not the model matrix. The NumPy twin is Mesh.transformed; the baker uses it too.
#version 330 core

layout(location = 0) in vec3 a_position;
layout(location = 1) in vec3 a_normal;
layout(location = 2) in vec2 a_uv;
layout(location = 3) in vec4 a_tangent;  // xyz, w = +1 or -1 (B = w * cross(N, T))
layout(location = 4) in vec2 a_uv1;      // TEXCOORD_1 (read where a texture asks for set 1)
layout(location = 5) in vec4 a_color;    // COLOR_0, linear (read with HAS_VERTEX_COLOR)

uniform mat4 u_world;
uniform mat3 u_world_inverse_transpose;
uniform mat4 u_view_projection;
uniform float u_det_sign;  // sign of det(world): a mirroring transform flips the handedness
#ifdef HAS_DISPLACEMENT
// The studio's displacement preview: each vertex moved along its normal by the relief the normal map shows
// (u_displacement world units per unit of height), so silhouettes follow the height; the shading stays the map's.
uniform sampler2D u_height_map;  // R: the height in [0, 1]
uniform mat3 u_height_uv;
uniform float u_displacement;
#endif

out vec3 v_world_position;
out vec3 v_normal;   // unit here, interpolated without normalising (the frame rule decides)
out vec4 v_tangent;
#if !defined(SHARED_UV) || defined(AOV_UV)
out vec2 v_uv;
#endif
#ifdef SHARED_UV
// Every texture of the draw reads one UV set through one transform (the usual case: no KHR_texture_transform):
// the transform is applied here, per vertex, instead of per pixel for each texture. Affine, so the same UV.
uniform mat3 u_shared_uv;
uniform int u_shared_set;
out vec2 v_shared_uv;
#endif
#ifdef HAS_UV1
out vec2 v_uv1;
#endif
#ifdef HAS_VERTEX_COLOR
out vec4 v_color;
#endif

void main() {
    vec3 position = a_position;
#ifdef HAS_DISPLACEMENT
    position += normalize(a_normal) * u_displacement * textureLod(u_height_map, (u_height_uv * vec3(a_uv, 1.0)).xy, 0.0).r;
#endif
    vec4 world_position = u_world * vec4(position, 1.0);
    v_world_position = world_position.xyz;
    vec3 n = u_world_inverse_transpose * a_normal;
    vec3 t = mat3(u_world) * a_tangent.xyz;
    float nn = dot(n, n), tt = dot(t, t);
    v_normal = nn > 0.0 ? n * inversesqrt(nn) : n;   // a missing tangent (zero) stays zero
    v_tangent = vec4(tt > 0.0 ? t * inversesqrt(tt) : t, a_tangent.w * u_det_sign);
#if !defined(SHARED_UV) || defined(AOV_UV)
    v_uv = a_uv;
#endif
#ifdef SHARED_UV
    v_shared_uv = (u_shared_uv * vec3(u_shared_set == 1 ? a_uv1 : a_uv, 1.0)).xy;
#endif
#ifdef HAS_UV1
    v_uv1 = a_uv1;
#endif
#ifdef HAS_VERTEX_COLOR
    v_color = a_color;
#endif
    gl_Position = u_view_projection * world_position;
}
