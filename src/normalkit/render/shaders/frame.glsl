// The per-pixel tangent frame (docs/conventions.md), one function: perturbed_normal(). Mirrored in NumPy by
// normalkit.frame.perturb_normal, and tested equal.
//   FRAME_ORTHONORMAL undefined: the MikkTSpace rule (Blender): unnormalised vN, vT; B = w cross(vN, vT).
//   FRAME_ORTHONORMAL defined:   the lecture's pixel shader: N = normalize(vN), Gram-Schmidt T, B = w cross(N, T).
struct Frame { vec3 t; vec3 b; vec3 n; };

Frame tangent_frame(vec3 vN, vec4 vT) {
    Frame f;
#ifdef FRAME_ORTHONORMAL
    f.n = normalize(vN);
    f.t = normalize(vT.xyz - dot(vT.xyz, f.n) * f.n);  // Gram-Schmidt: exactly 90 degrees from N
    f.b = vT.w * cross(f.n, f.t);
#else
    f.n = vN;
    f.t = vT.xyz;
    f.b = vT.w * cross(vN, vT.xyz);
#endif
    return f;
}

// m: the unpacked map sample (rgb * 2 - 1) with glTF's scale already on m.xy
vec3 perturbed_normal(Frame f, vec3 m) {
    return normalize(m.x * f.t + m.y * f.b + m.z * f.n);
}
