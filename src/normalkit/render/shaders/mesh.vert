// The lecture's vertex stage: normals by the world inverse-transpose, tangents by the world matrix.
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

out vec3 v_world_position;
out vec3 v_normal;   // interpolated, not normalised (the frame rule decides)
out vec4 v_tangent;
out vec2 v_uv;
out vec2 v_uv1;
out vec4 v_color;

void main() {
    vec4 world_position = u_world * vec4(a_position, 1.0);
    v_world_position = world_position.xyz;
    v_normal = u_world_inverse_transpose * a_normal;
    v_tangent = vec4(mat3(u_world) * a_tangent.xyz, a_tangent.w * u_det_sign);
    v_uv = a_uv;
    v_uv1 = a_uv1;
    v_color = a_color;
    gl_Position = u_view_projection * world_position;
}
