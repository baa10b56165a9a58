// The studio's WebGL2 renderer: the OpenGL renderer's shaders (render/shaders/, served by /shaders/ with only
// the version and precision lines changed) and the same uniforms, camera and texture rules as
// normalkit.render.Renderer, so the browser shows what `normalkit render` draws.

// ------------------------------------------------------------------ matrices (column-major Float32Array)
function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
function norm(a) { const l = Math.hypot(a[0], a[1], a[2]); return [a[0] / l, a[1] / l, a[2] / l]; }
function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// camera.look_at: rows s, u, -f; translation -R eye
export function lookAt(eye, target, up = [0, 1, 0]) {
  const f = norm(sub(target, eye));
  let s = cross(f, up);
  if (Math.hypot(...s) < 1e-9) s = cross(f, Math.abs(f[1]) > 0.9 ? [0, 0, 1] : [0, 1, 0]);
  s = norm(s);
  const u = cross(s, f);
  const m = new Float32Array(16);
  const rows = [s, u, [-f[0], -f[1], -f[2]]];
  for (let r = 0; r < 3; r++) {
    for (let c = 0; c < 3; c++) m[c * 4 + r] = rows[r][c];
    m[12 + r] = -dot(rows[r], eye);
  }
  m[15] = 1;
  return m;
}

// camera.perspective
export function perspective(fovDeg, aspect, near, far) {
  const f = 1 / Math.tan((fovDeg * Math.PI) / 360);
  const m = new Float32Array(16);
  m[0] = f / aspect; m[5] = f;
  m[10] = (far + near) / (near - far); m[14] = (2 * far * near) / (near - far);
  m[11] = -1;
  return m;
}

export function multiply(a, b) {
  const m = new Float32Array(16);
  for (let c = 0; c < 4; c++) for (let r = 0; r < 4; r++) {
    let v = 0;
    for (let k = 0; k < 4; k++) v += a[k * 4 + r] * b[c * 4 + k];
    m[c * 4 + r] = v;
  }
  return m;
}

const IDENTITY4 = new Float32Array([1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]);
const IDENTITY3 = new Float32Array([1, 0, 0, 0, 1, 0, 0, 0, 1]);

function uvMatrix(scale) {  // TextureRef.uv_matrix for a plain scale: column-major mat3
  return new Float32Array([scale[0], 0, 0, 0, scale[1], 0, 0, 0, 1]);
}

export function base64Bytes(b64) {  // the server's base64 arrays and images, as bytes
  const bin = atob(b64);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return bytes;
}

function decode(b64, Type) {
  return new Type(base64Bytes(b64).buffer);
}

// ------------------------------------------------------------------ the renderer
export class Viewer {
  constructor(canvas) {
    this.canvas = canvas;
    const gl = canvas.getContext("webgl2", { antialias: false, premultipliedAlpha: false, preserveDrawingBuffer: true });
    if (!gl) throw new Error("this browser has no WebGL2");
    this.gl = gl;
    this.sources = {};
    this.programs = new Map();
    this.mesh = null;
    this.textures = {};
  }

  async source(name, defines) {
    const key = `${name}|${defines.join(",")}`;
    if (!this.sources[key]) {
      const r = await fetch(`/shaders/${name}?defines=${defines.join(",")}`);
      if (!r.ok) throw new Error(`shader ${name}: ${r.status}`);
      this.sources[key] = await r.text();
    }
    return this.sources[key];
  }

  async program(defines) {
    const key = [...defines].sort().join(",");
    if (this.programs.has(key)) return this.programs.get(key);
    const gl = this.gl;
    const sorted = [...defines].sort();
    const compile = (type, text) => {
      const s = gl.createShader(type);
      gl.shaderSource(s, text);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(gl.getShaderInfoLog(s));
      return s;
    };
    const p = gl.createProgram();
    gl.attachShader(p, compile(gl.VERTEX_SHADER, await this.source("mesh.vert", sorted)));
    gl.attachShader(p, compile(gl.FRAGMENT_SHADER, await this.source("mesh.frag", sorted)));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(p));
    this.programs.set(key, p);
    return p;
  }

  setMesh(payload) {
    const gl = this.gl;
    if (this.mesh) { gl.deleteVertexArray(this.mesh.vao); for (const b of this.mesh.buffers) gl.deleteBuffer(b); }
    const vao = gl.createVertexArray();
    gl.bindVertexArray(vao);
    const buffers = [];
    const attrib = (loc, data, size) => {  // locations as mesh.vert's layout qualifiers
      const b = gl.createBuffer();
      gl.bindBuffer(gl.ARRAY_BUFFER, b);
      gl.bufferData(gl.ARRAY_BUFFER, data, gl.STATIC_DRAW);
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, size, gl.FLOAT, false, 0, 0);
      buffers.push(b);
    };
    const position = decode(payload.position, Float32Array);
    const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    for (let i = 0; i < position.length; i++) {
      lo[i % 3] = Math.min(lo[i % 3], position[i]);
      hi[i % 3] = Math.max(hi[i % 3], position[i]);
    }
    attrib(0, position, 3);
    attrib(1, decode(payload.normal, Float32Array), 3);
    attrib(2, decode(payload.uv, Float32Array), 2);
    attrib(3, decode(payload.tangent, Float32Array), 4);
    const ib = gl.createBuffer();
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, ib);
    const index = decode(payload.index, Uint32Array);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, index, gl.STATIC_DRAW);
    buffers.push(ib);
    gl.bindVertexArray(null);
    const uv = decode(payload.uv, Float32Array);
    let world = 0, flat = 0;  // areas: the mesh's, and its triangles' in UV set 0
    for (let f = 0; f < index.length; f += 3) {
      const [a, b, c] = [index[f], index[f + 1], index[f + 2]];
      const e1 = [0, 1, 2].map((k) => position[b * 3 + k] - position[a * 3 + k]);
      const e2 = [0, 1, 2].map((k) => position[c * 3 + k] - position[a * 3 + k]);
      world += Math.hypot(...cross(e1, e2)) / 2;
      flat += Math.abs((uv[b * 2] - uv[a * 2]) * (uv[c * 2 + 1] - uv[a * 2 + 1]) -
                       (uv[c * 2] - uv[a * 2]) * (uv[b * 2 + 1] - uv[a * 2 + 1])) / 2;
    }
    this.mesh = { vao, buffers, count: index.length, name: payload.name, triangles: payload.triangles, lo, hi,
                  worldPerUv: flat > 0 ? Math.sqrt(world / flat) : 0 };  // world units per UV unit (areas' ratio)
  }

  // The mesh's extent across the canvas for the settings' camera, [x0, x1] in [0, 1] (its bounding box's
  // corners projected as the draw projects them): where the lit plane's wipe runs.
  screenSpanX(s) {
    const w = this.canvas.width, h = this.canvas.height;
    const dist = Math.hypot(...sub(s.eye, s.target));
    const vp = multiply(perspective(s.fov, w / h, Math.max(dist * 0.01, 1e-4), dist * 10 + 10), lookAt(s.eye, s.target));
    let x0 = 1, x1 = 0;
    for (let k = 0; k < 8; k++) {
      const p = [k & 1 ? this.mesh.hi[0] : this.mesh.lo[0], k & 2 ? this.mesh.hi[1] : this.mesh.lo[1],
                 k & 4 ? this.mesh.hi[2] : this.mesh.lo[2]];
      const cx = vp[0] * p[0] + vp[4] * p[1] + vp[8] * p[2] + vp[12];
      const cw = vp[3] * p[0] + vp[7] * p[1] + vp[11] * p[2] + vp[15];
      const x = Math.min(1, Math.max(0, (cx / cw + 1) / 2));
      x0 = Math.min(x0, x); x1 = Math.max(x1, x);
    }
    return x1 > x0 ? [x0, x1] : [0, 1];
  }

  // A vertical line, two pixels wide, at x in [0, 1] of the canvas (the wipe's divider).
  divider(x) {
    const gl = this.gl, w = this.canvas.width;
    gl.enable(gl.SCISSOR_TEST);
    gl.scissor(Math.round(x * w) - 1, 0, 2, this.canvas.height);
    gl.clearColor(1, 1, 1, 1);
    gl.clear(gl.COLOR_BUFFER_BIT);
    gl.disable(gl.SCISSOR_TEST);
  }

  // Renderer._upload: mipmapped RGBA, REPEAT, LINEAR_MIPMAP_LINEAR; colour as SRGB8_ALPHA8 (the GPU linearises
  // when sampling), the normal map as UNORM8 (samples exactly c / 255).
  setTexture(kind, image) {
    if (this.textures[kind]) this.gl.deleteTexture(this.textures[kind]);
    this.textures[kind] = this.makeTexture(image, kind === "base");
  }

  makeTexture(image, srgb) {  // a texture of its own (a loaded model's material textures)
    const gl = this.gl;
    const t = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, t);
    gl.pixelStorei(gl.UNPACK_COLORSPACE_CONVERSION_WEBGL, gl.NONE);
    gl.pixelStorei(gl.UNPACK_PREMULTIPLY_ALPHA_WEBGL, false);
    gl.texImage2D(gl.TEXTURE_2D, 0, srgb ? gl.SRGB8_ALPHA8 : gl.RGBA8, gl.RGBA, gl.UNSIGNED_BYTE, image);
    gl.generateMipmap(gl.TEXTURE_2D);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR_MIPMAP_LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.REPEAT);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.REPEAT);
    return t;
  }

  // The PBR path's environment (GET /api/environment): Renderer._environment and _brdf_lut, as half floats.
  setEnvironment(payload) {
    const gl = this.gl;
    const half = (b64) => decode(b64, Uint16Array);
    const env = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, env);
    payload.levels.forEach((lv, k) => gl.texImage2D(gl.TEXTURE_2D, k, gl.RGBA16F, lv.width, lv.height, 0, gl.RGBA,
                                                     gl.HALF_FLOAT, half(lv.data)));
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAX_LEVEL, payload.levels.length - 1);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR_MIPMAP_LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.REPEAT);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
    const lut = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, lut);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RG16F, payload.lut.size, payload.lut.size, 0, gl.RG, gl.HALF_FLOAT,
                  half(payload.lut.data));
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
    this.environment = { env, lut, sh: new Float32Array(payload.sh), maxLod: payload.levels.length - 1,
                         keyLux: payload.key_lux };
  }

  // One frame. s: {eye, target, fov, lights: [{position: [x,y,z,w], color: [r,g,b]}], ambient, specular,
  // shininess, shading, frame, debug, uvScale, yFlip, ignoreW, scissor: [x0, x1] in [0, 1] (optional),
  // lighting: "phong" | "pbr", metallic, roughness (pbr: the studio environment, neutral tone mapping),
  // parts (optional): [{first, count, material}] drawn each with its own material (a loaded model's, see
  // modelMaterial), else the whole mesh with the generated map, the image's colour and the sliders' factors}
  async draw(s, { clear = true } = {}) {
    const gl = this.gl;
    if (!this.mesh) return;
    const w = this.canvas.width, h = this.canvas.height;
    gl.viewport(0, 0, w, h);
    gl.disable(gl.SCISSOR_TEST);
    if (clear) {  // the whole canvas, before any scissor
      gl.clearColor(0, 0, 0, 0);
      gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    }
    if (s.scissor) {
      gl.enable(gl.SCISSOR_TEST);
      const x0 = Math.round(s.scissor[0] * w), x1 = Math.round(s.scissor[1] * w);
      gl.scissor(x0, 0, Math.max(0, x1 - x0), h);
    }
    gl.enable(gl.DEPTH_TEST);
    gl.frontFace(gl.CCW);
    gl.bindVertexArray(this.mesh.vao);
    const studio = { baseColor: [1, 1, 1, 1], metallic: s.metallic ?? 0, roughness: s.roughness ?? 0.5,
                     textures: { normal: this.textures[s.normalSlot || "normal"], base: this.textures.base },
                     uv: uvMatrix(s.uvScale) };  // the A/B compare's A lives in its own slot
    for (const part of s.parts || [{ first: 0, count: this.mesh.count, material: studio }]) {
      await this.drawPart(s, part.material, part.first, part.count);
    }
    gl.bindVertexArray(null);
  }

  async drawPart(s, m, first, count) {
    const gl = this.gl;
    const defines = [];
    const mapped = s.shading === "normal-mapped" || s.shading === "world-space";
    const tex = m.textures;
    if (mapped && tex.normal) defines.push("HAS_NORMAL_MAP");
    if (tex.base && !s.debug) defines.push("HAS_BASE_COLOR_MAP");
    if (s.frame === "orthonormal") defines.push("FRAME_ORTHONORMAL");
    if (s.shading !== "normal-mapped") defines.push("NORMALS_" + s.shading.toUpperCase().replace("-", "_"));
    if (s.debug) defines.push(s.debug, "AOV_AS_COLOR");
    const pbr = s.lighting === "pbr" && !s.debug;
    if (pbr) {
      defines.push("LIGHTING_PBR", "TONEMAP_NEUTRAL");
      if (this.environment) defines.push("HAS_ENVIRONMENT");
      if (this.environment && s.energyCompensation) defines.push("ENERGY_COMPENSATION");  // the LUT is bound
      if (s.specularAa) defines.push("SPECULAR_AA");
      if (tex.metallicRoughness) defines.push("HAS_METALLIC_ROUGHNESS_MAP");
      if (tex.occlusion && this.environment) defines.push("HAS_OCCLUSION_MAP");
    }
    if (tex.emissive && !s.debug) defines.push("HAS_EMISSIVE_MAP");
    const displace = s.displacement > 0 && this.textures.height && tex.normal === this.textures[s.normalSlot || "normal"];
    if (displace) defines.push("HAS_DISPLACEMENT");  // the generated map's relief, on the mesh it is drawn on
    defines.push(`LIGHTS_${Math.min(s.lights.length, 8)}`);  // the lights written out, not looped (lights.glsl)
    if (s.lights.every((l) => l.position[3] === 0)) defines.push("LIGHTS_DIRECTIONAL");
    defines.push("SHARED_UV");  // every texture through m.uv on UV set 0: transformed per vertex (mesh.vert)
    if (m.alphaMode === "MASK") defines.push("ALPHA_MASK");
    if (m.doubleSided) defines.push("DOUBLE_SIDED");
    if (m.doubleSided) gl.disable(gl.CULL_FACE); else gl.enable(gl.CULL_FACE);
    const p = await this.program(defines);
    gl.useProgram(p);
    const w = this.canvas.width, h = this.canvas.height;
    const dist = Math.hypot(...sub(s.eye, s.target));
    const near = Math.max(dist * 0.01, 1e-4), far = dist * 10 + 10;  // Camera.matrices
    const view = lookAt(s.eye, s.target);
    const vp = multiply(perspective(s.fov, w / h, near, far), view);
    const u = (name) => gl.getUniformLocation(p, name);
    gl.uniformMatrix3fv(u("u_view_rotation"), false, [0, 1, 2, 4, 5, 6, 8, 9, 10].map((i) => view[i]));
    gl.uniformMatrix4fv(u("u_world"), false, IDENTITY4);
    gl.uniformMatrix3fv(u("u_world_inverse_transpose"), false, IDENTITY3);
    gl.uniformMatrix4fv(u("u_view_projection"), false, vp);
    gl.uniform1f(u("u_det_sign"), 1);
    gl.uniform3fv(u("u_eye"), s.eye);
    gl.uniform4fv(u("u_base_color"), m.baseColor);
    gl.uniform1f(u("u_normal_y_sign"), s.yFlip ? -1 : 1);
    gl.uniform1f(u("u_handedness_use"), s.ignoreW ? 0 : 1);
    gl.uniform3fv(u("u_ambient"), [s.ambient, s.ambient, s.ambient]);
    gl.uniform1f(u("u_specular"), s.specular);
    gl.uniform1f(u("u_shininess"), s.shininess);
    gl.uniform1f(u("u_exposure"), 1);  // tonemap.glsl: no exposure change
    gl.uniform1f(u("u_metallic"), m.metallic);
    gl.uniform1f(u("u_roughness"), m.roughness);
    gl.uniform3fv(u("u_emissive"), m.emissive || [0, 0, 0]);
    gl.uniform1f(u("u_alpha_cutoff"), m.alphaCutoff ?? 0.5);
    gl.uniform1f(u("u_occlusion_strength"), m.occlusionStrength ?? 1);
    if (pbr && this.environment) {
      const e = this.environment;
      gl.activeTexture(gl.TEXTURE5);
      gl.bindTexture(gl.TEXTURE_2D, e.env);
      gl.uniform1i(u("u_env_specular"), 5);
      gl.activeTexture(gl.TEXTURE6);
      gl.bindTexture(gl.TEXTURE_2D, e.lut);
      gl.uniform1i(u("u_brdf_lut"), 6);
      gl.uniform3fv(u("u_env_sh"), e.sh);
      gl.uniform1f(u("u_env_max_lod"), e.maxLod);
      gl.uniform1f(u("u_env_intensity"), 1);
    }
    gl.uniform1i(u("u_light_count"), s.lights.length);
    const pos = new Float32Array(32), col = new Float32Array(24);
    const lux = pbr && this.environment ? this.environment.keyLux : 1;  // the slider is relative to the default light
    s.lights.forEach((l, i) => { pos.set(l.position, i * 4); col.set(l.color.map((c) => c * lux), i * 3); });
    gl.uniform4fv(u("u_light_position"), pos);
    gl.uniform3fv(u("u_light_color"), col);
    const slots = [["normal", "u_normal", 0], ["base", "u_base_color", 1], ["metallicRoughness", "u_metallic_roughness", 2],
                   ["occlusion", "u_occlusion", 3], ["emissive", "u_emissive", 4]];  // units 5, 6: environment
    for (const [k, prefix, unit] of slots) {
      if (!tex[k]) continue;
      gl.activeTexture(gl.TEXTURE0 + unit);
      gl.bindTexture(gl.TEXTURE_2D, tex[k]);
      gl.uniform1i(u(prefix + "_map"), unit);
      gl.uniformMatrix3fv(u(prefix + "_uv"), false, m.uv || IDENTITY3);
      gl.uniform1i(u(prefix + "_set"), 0);
    }
    gl.uniformMatrix3fv(u("u_shared_uv"), false, m.uv || IDENTITY3);
    gl.uniform1i(u("u_shared_set"), 0);
    gl.uniform1f(u("u_normal_scale"), m.normalScale ?? 1);
    if (displace) {
      gl.activeTexture(gl.TEXTURE7);
      gl.bindTexture(gl.TEXTURE_2D, this.textures.height);
      gl.uniform1i(u("u_height_map"), 7);
      gl.uniformMatrix3fv(u("u_height_uv"), false, m.uv || IDENTITY3);
      gl.uniform1f(u("u_displacement"), s.displacement);
    }
    gl.drawElements(gl.TRIANGLES, count, gl.UNSIGNED_INT, first * 4);
  }
}
