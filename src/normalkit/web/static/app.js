// normalkit studio: the page. Its option controls are built from the schema that /api/state serves, which is
// made from the options' one declaration (normalkit/generate/options.py): names, kinds, defaults, ranges, choices,
// help and the control each one gets. No option is listed here. Every change asks the server for the map at full
// resolution, dropping the request before it (AbortController here, a sequence number there), and the views draw it.
import { Viewer, base64Bytes } from "./gl.js";

const $ = (id) => document.getElementById(id);
const TOKEN = document.querySelector('meta[name="normalkit-token"]').content;
let OPTIONS = [];       // the schema's entries that have a control in the Generate panel (built in setUp)
const isSlider = (o) => o.control && o.control.widget === "slider";
let state = null;       // /api/state
let seq = 0;
const CLIENT = Math.random().toString(36).slice(2, 12);  // this page's own sequence of map requests
let inflight = null;    // AbortController of the newest map request
let mapImage = null;    // ImageBitmap of the current map (full resolution)
let heightImage = null;
let heightTexels = 0;     // how tall the height's white is, in texels (the server says: the relief the map shows)
let heightStale = false;  // the 3D view's height texture (displacement) is made from heightImage when it draws
function displacing() { return view === "3d" && Number($("displacement").value) > 0; }
const surfaces = { ao: null, curvature: null, roughness: null };  // the AO, curvature and roughness views' images (made for their tab)
let textureStale = true;  // the GL texture is made from mapImage when a GL view draws (not on every 2D change)
let albedoImage = null;
const baked = {};         // normalkit studio --bake: the bake's maps by name (ImageBitmaps, fetched when shown)
let bakeActive = false;   // the 3D view shows the bake's low-poly with its own maps (not the generated map)
let view = "3d";
let viewer = null;
let zoom = { scale: 0, x: 0, y: 0 };  // scale 0: fit
const camera = { azimuth: 20, elevation: 15, distance: 3.4, target: [0, 0, 0], fov: 40 };
let moving = false, idleTimer = null;

function say(text, isError = false) {  // the status line at the foot of the page: always on screen
  const m = $("message");
  m.textContent = text;
  m.title = text;
  m.className = isError ? "error" : "";
}

let busyCount = 0;
function busy(delta) {  // the spinner in the status line, while any request runs
  busyCount = Math.max(0, busyCount + delta);
  $("busy").hidden = busyCount === 0;
  document.body.dataset.busy = busyCount ? "1" : "0";
}

function clearErrors() {
  for (const el of document.querySelectorAll("[aria-invalid=true]")) el.removeAttribute("aria-invalid");
  for (const el of document.querySelectorAll(".field-error")) el.textContent = "";
}

function showError(e, fallback = null) {  // in the status line, and beside the control it names ("strength: ...")
  const text = e.message || String(e);
  say(text, true);
  const name = (text.match(/^([a-z_]+):/) || [])[1];
  const o = OPTIONS.find((x) => x.name === name) || (fallback && OPTIONS.find((x) => x.name === fallback));
  const target = o ? o.name : (name && $(name + "_err") ? name : fallback);
  if (!target || !$(target + "_err")) return;
  $(target + "_err").textContent = text;
  $(target).setAttribute("aria-invalid", "true");
  if ($(target + "_n")) $(target + "_n").setAttribute("aria-invalid", "true");
}

async function api(path, init = {}) {  // every /api/ request carries the page's token (the server asks for it)
  const r = await fetch(path, { ...init, headers: { "X-Normalkit-Token": TOKEN, ...(init.headers || {}) } });
  if (!r.ok && r.status !== 204) {
    let text = `${r.status}`;
    try { text = (await r.json()).error || text; } catch { /* not JSON */ }
    throw new Error(text);
  }
  return r;
}

function option(name) { return state.options.find((o) => o.name === name); }

// A slider's value is its number box's: the box takes the option's whole range (the command's), the slider's
// end only stops moving. So a typed 128 is 128 in the box, the map and the command.
function valueOf(o) { return isSlider(o) ? $(o.name + "_n").value : $(o.name).value; }

function setValue(o, v) {
  const el = $(o.name);
  if (o.kind === "switch") { el.checked = !!v && v !== "0"; return; }
  el.value = v ?? "";
  if (isSlider(o)) $(o.name + "_n").value = v ?? "";
}

function options() {
  const q = new URLSearchParams();
  const groups = new Set();  // options that exclude each other: the first one set wins
  for (const o of OPTIONS) {
    const el = $(o.name);
    if (o.kind === "switch") { if (el.checked) q.set(o.name, "1"); continue; }
    const value = valueOf(o);
    if (value === "" || value === String(o.default ?? "")) continue;
    if (o.exclusive && groups.has(o.exclusive)) continue;
    if (o.exclusive) groups.add(o.exclusive);
    q.set(o.name, value);
  }
  return q;
}

function query(extra = {}) {
  const q = options();
  q.set("image", $("image").value);
  for (const [k, v] of Object.entries(extra)) q.set(k, v);
  if (q.get("bits") === String(option("bits").default)) q.delete("bits");  // the command's default
  return q;
}

// ------------------------------------------------------------------ set-up
async function loadState(select) {
  state = await (await api("/api/state")).json();
  const img = $("image");
  const keep = select || img.value;
  img.innerHTML = "";
  for (const im of state.images) {
    const o = document.createElement("option");
    o.value = im.id;
    o.textContent = `${im.name} (${im.width}×${im.height})`;
    img.append(o);
  }
  if (keep && state.images.some((i) => i.id === keep)) img.value = keep;
}

function fillSelect(id, values, value) {
  const el = $(id);
  for (const v of values) {
    if ([...el.options].some((o) => o.value === String(v))) continue;
    const o = document.createElement("option");
    o.value = String(v);
    o.textContent = String(v);
    el.append(o);
  }
  if (value !== undefined && value !== null) el.value = String(value);
}

function resetOptions() {
  for (const o of OPTIONS) setValue(o, o.default ?? "");
}

// ------------------------------------------------------------------ undo and redo over option changes
const history = { past: [], future: [], current: null };
function snapshot() { return Object.fromEntries(OPTIONS.map((o) => [o.name, o.kind === "switch" ? $(o.name).checked : valueOf(o)])); }
function record() {  // on each committed change (a slider let go, a choice made): one step of the history
  const s = snapshot();
  if (history.current && JSON.stringify(s) === JSON.stringify(history.current)) return;
  if (history.current) history.past.push(history.current);
  if (history.past.length > 200) history.past.shift();
  history.current = s;
  history.future = [];
}
function restore(s) { for (const o of OPTIONS) setValue(o, s[o.name]); history.current = s; refresh(); }
function undo() { if (history.past.length) { history.future.push(history.current); restore(history.past.pop()); } }
function redo() { if (history.future.length) { history.past.push(history.current); restore(history.future.pop()); } }

function make(tag, props = {}) { return Object.assign(document.createElement(tag), props); }

function describe(o) {  // the help, with the unit and the range, as --help shows them
  const range = o.min !== null || o.max !== null
    ? ` (${o.min === null ? "(-inf" : (o.min_open ? "(" : "[") + o.min}, ${o.max === null ? "inf)" : o.max + (o.max_open ? ")" : "]")})` : "";
  return `${o.help}${o.unit ? ` [${o.unit}]` : ""}${range}`;
}

function errorLine(o) { return make("p", { id: o.name + "_err", className: "field-error", role: "alert" }); }

function control(o) {  // one option's control, from its schema entry
  const c = o.control, label = make("label", { htmlFor: o.name, textContent: (c.label || o.name) + (o.unit ? ` (${o.unit})` : "") });
  label.title = describe(o);
  if (isSlider(o)) {
    const box = make("div", { className: "slider" });
    const lo = c.min ?? o.min ?? 0, hi = c.max ?? o.max, step = c.step ?? "any";
    const range = make("input", { id: o.name, type: "range", min: lo, max: hi, step, title: describe(o) });
    const num = make("input", { id: o.name + "_n", type: "number", min: lo, step, title: describe(o) });
    if (o.max !== null) num.max = o.max_open ? hi : o.max;
    num.setAttribute("aria-label", `${label.textContent} value`);
    box.append(label, range, num, errorLine(o));
    return [box];
  }
  if (o.kind === "switch") {
    const box = make("div", { className: "checks" });
    box.append(make("input", { id: o.name, type: "checkbox", title: describe(o) }), label);
    return [box, errorLine(o)];
  }
  if (o.kind === "choice") {
    const sel = make("select", { id: o.name, title: describe(o) });
    if (o.optional) sel.append(make("option", { value: "", textContent: "(off)" }));
    for (const v of o.choices) sel.append(make("option", { value: String(v), textContent: String(v) }));
    return [label, sel, errorLine(o)];
  }
  return [label, make("input", { id: o.name, type: "text", placeholder: c.placeholder || "", title: describe(o) }),
          errorLine(o)];
}

function formatBits() {  // only the formats the map can be (height: no TGA), the depths the format holds (TGA: 8)
  const formats = state.maps[$("map").value] || state.formats;
  for (const opt of $("format").options) opt.disabled = !formats.includes(opt.value);
  if (!formats.includes($("format").value)) $("format").value = formats[0];
  // a height file is 16-bit (or float) whatever Bits says: no depth to choose for it
  const held = $("map").value === "height" ? [] : state.format_bits[$("format").value] || [];
  for (const opt of $("bits").options) opt.disabled = !held.includes(Number(opt.value));
  $("bits").disabled = held.length === 0;
  if (held.length && !held.includes(Number($("bits").value))) $("bits").value = String(held[0]);
}

function setUp() {
  const box = $("generate_controls");
  box.replaceChildren();
  OPTIONS = state.options.filter((o) => o.control && (!o.control.panel || o.control.panel === "maps"));
  $("maps_controls").replaceChildren();
  for (const o of OPTIONS) (o.control.panel === "maps" ? $("maps_controls") : box).append(...control(o));
  for (const o of state.options.filter((x) => x.control && x.control.panel === "download")) {
    fillSelect(o.name, o.choices, o.default);  // the Export panel's own (bits)
    $(o.name).title = describe(o);
  }
  const conv = Object.fromEntries(state.convert.map((o) => [o.name, o]));  // convert's options, from its schema
  fillSelect("conv_to", conv.to.choices, conv.to.default);
  fillSelect("conv_from", conv.source_y.choices);
  fillSelect("conv_bits", conv.bits.choices, conv.bits.default);
  for (const [id, name] of [["conv_to", "to"], ["conv_from", "source_y"], ["conv_bits", "bits"], ["conv_renorm", "renormalize"]])
    $(id).title = describe(conv[name]);
  fillSelect("format", state.formats, "png");
  fillSelect("map", Object.keys(state.maps), "normal");
  formatBits();
  fillSelect("mesh", state.meshes, "sphere");
  if (state.bake) {  // normalkit studio --bake: its maps in the Baked tab, its low-poly in the Mesh list
    fillSelect("baked_map", state.bake.maps, "normal");
    document.querySelector('[data-view="baked"]').hidden = false;
    $("mesh").append(make("option", { value: "bake", textContent: `bake: ${state.bake.name} (its own maps)` }));
  }
  resetOptions();
}

async function bakedImage(name) {
  if (!baked[name]) baked[name] = await bitmap(await api("/api/bake/map.png?" + new URLSearchParams({ map: name })));
  return baked[name];
}

// ------------------------------------------------------------------ the map, from the server
async function bitmap(r) { return createImageBitmap(await r.blob(), { colorSpaceConversion: "none", premultiplyAlpha: "none" }); }

// Live at production sizes: while a slider moves, a reduced preview (every k-th texel, at most LIVE_MAX on a side:
// the server scales slopes and blur so it looks like the full map) is painted at the full map's size; the full
// map follows when the slider has been still for FULL_AFTER_MS. Only the newest request is alive.
// ------------------------------------------------------------------ A/B compare: A is a kept option set and its
// full map; B is always the current options. Split shows A left of the middle and B right of it, in the 2D views
// and in 3D; "A only" shows A where B was. Swap makes A current (one step of the undo history).
const compareA = { options: null, image: null };
function compareMode() { return compareA.image ? $("compare").value : "off"; }
function optionDiff(a, b) {  // "strength 2 / 10, kernel sobel / scharr": where A and B differ
  const out = [];
  for (const o of OPTIONS) if (String(a[o.name]) !== String(b[o.name])) out.push(`${o.name} ${a[o.name]} / ${b[o.name]}`);
  return out.length ? out.join(", ") : "the same options";
}
async function fullMap(q, signal) {  // the map of a query string at full size, as an ImageBitmap
  const r = await api("/api/map.rgba?" + q, { signal });
  const w = Number(r.headers.get("x-normalkit-width")), h = Number(r.headers.get("x-normalkit-height"));
  const pixels = new ImageData(new Uint8ClampedArray(await r.arrayBuffer()), w, h);
  return createImageBitmap(pixels, { colorSpaceConversion: "none", premultiplyAlpha: "none" });
}
async function keepA() {
  try {
    busy(+1);
    const options = snapshot();
    compareA.image = reduced || !mapImage ? await fullMap(query()) : mapImage;
    compareA.options = options;
    if (viewer) viewer.setTexture("normalA", compareA.image);
    $("compare").disabled = $("swap_ab").disabled = false;
    if ($("compare").value === "off") $("compare").value = "split";
    say("A kept: " + optionDiff(options, snapshot()));
    await draw();
  } catch (e) { showError(e); } finally { busy(-1); }
}
function swapAB() {
  if (!compareA.options) return;
  const a = compareA.options;
  compareA.options = snapshot();
  if (mapImage && !reduced) {
    compareA.image = mapImage;
    if (viewer) viewer.setTexture("normalA", compareA.image);
  }
  restore(a);  // the map of A is made again as the current one (the same bytes)
  record();
}

const LIVE_MAX = 512, FULL_AFTER_MS = 200;
let fullTimer = null;
let reduced = false;  // the map on screen is a reduced preview

function sourceSize() {
  const im = state && state.images.find((i) => i.id === $("image").value);
  return im ? [im.width, im.height] : null;
}

// While a control moves: one preview in flight at a time, and when it is painted the newest value's (a drag sends
// an input every frame, faster than a map comes back: cancelling each for the next would paint none). A large
// source gets reduced previews, and its full map when the control rests (let go, or FULL_AFTER_MS still).
let liveBusy = false, liveAgain = false;

function refreshLive() {
  clearTimeout(fullTimer);
  const size = sourceSize();
  const large = size && Math.max(...size) > 2 * LIVE_MAX;  // small: the full map is as quick
  if (large) fullTimer = setTimeout(() => refresh(), FULL_AFTER_MS);
  sendLive(large);
}

function sendLive(large) {
  if (liveBusy) { liveAgain = true; return; }
  liveBusy = true;
  refresh(large ? { max: String(LIVE_MAX) } : {}).finally(() => {
    liveBusy = false;
    if (liveAgain) { liveAgain = false; sendLive(large); }
  });
}

function controlRests() {  // a slider let go: its full map now (a reduced preview still in flight is dropped)
  const size = sourceSize();
  if (!size || Math.max(...size) <= 2 * LIVE_MAX) return;
  clearTimeout(fullTimer);
  liveAgain = false;
  refresh();
}

async function refresh(extra = {}) {
  if (!extra.max) { clearTimeout(fullTimer); liveAgain = false; }  // the full map: no reduced one after it
  if (inflight) inflight.abort();  // the newest value wins: the old request is dropped here and on the server
  const ctl = inflight = new AbortController();
  const n = ++seq;
  const t0 = performance.now();
  busy(+1);
  try {
    const r = await api("/api/map.rgba?" + query({ view: `map-${CLIENT}`, seq: String(n), ...extra }),
                        { signal: ctl.signal });
    if (r.status === 204 || ctl.signal.aborted) return;
    const w = Number(r.headers.get("x-normalkit-width")), h = Number(r.headers.get("x-normalkit-height"));
    const pixels = new ImageData(new Uint8ClampedArray(await r.arrayBuffer()), w, h);
    if (ctl.signal.aborted) return;
    mapImage = await createImageBitmap(pixels, { colorSpaceConversion: "none", premultiplyAlpha: "none" });
    reduced = !!extra.max;
    textureStale = true;
    if ((view === "height" || displacing()) && !reduced) {
      const h = await api("/api/height.png?" + query(), { signal: ctl.signal });
      heightImage = await bitmap(h);
      heightTexels = Number(h.headers.get("x-normalkit-height-texels")) || 0;
      heightStale = true;
    }
    for (const k in surfaces) surfaces[k] = null;  // made again when their tab shows
    if (view in surfaces && !reduced) {
      const r2 = await api("/api/surface.png?" + query({ map: view }), { signal: ctl.signal });
      surfaces[view] = await bitmap(r2);
    }
    document.body.dataset.seq = String(n);
    await draw();
    document.body.dataset.painted = String(n);  // the map for request n is on screen
    clearErrors();
    const ms = Math.round(performance.now() - t0);
    const note = r.headers.get("x-normalkit-note");  // the command's note for these options (a seam, ...)
    const seam = note ? `; note: ${note}` : "";
    say((reduced ? `reduced preview (${mapImage.width}×${mapImage.height}) on screen ${ms} ms after the change; the full map follows`
                 : `${mapImage.width}×${mapImage.height} map on screen ${ms} ms after the change`) + seam);
    document.body.dataset.reduced = reduced ? "1" : "0";
    document.dispatchEvent(new CustomEvent("painted", { detail: n }));
    if (!reduced) updateCommand();
  } catch (e) {
    if (e.name !== "AbortError") showError(e);
  } finally {
    busy(-1);
  }
}

let albedoFor = null;  // the image whose colour texture the GL view has: fetched when a GL view first needs it

async function loadAlbedo() {
  const id = $("image").value;
  if (albedoFor === id) return;
  const r = await api("/api/albedo.png?" + new URLSearchParams({ image: id }));
  albedoImage = await bitmap(r);
  albedoFor = id;
  if (viewer) viewer.setTexture("base", albedoImage);
}

async function updateCommand() {
  try {
    const r = await api("/api/command?" + query({ format: $("format").value, bits: $("bits").value, map: $("map").value }));
    $("command").value = (await r.json()).command;
  } catch (e) { $("command").value = e.message; }
}

// ------------------------------------------------------------------ 2D views: map, height, tiling (zoom, pan)
function draw2d() {
  const c = $("flat");
  const img = view === "baked" ? baked[$("baked_map").value]
    : view === "height" ? heightImage : view in surfaces ? surfaces[view] : mapImage;
  if (!img) return;
  const box = $("pan").getBoundingClientRect();
  const cw = Math.max(1, Math.floor(box.width)), ch = Math.max(1, Math.floor(box.height));
  if (c.width !== cw || c.height !== ch) { c.width = cw; c.height = ch; }  // resizing reallocates: only on change
  const ctx = c.getContext("2d");
  ctx.imageSmoothingEnabled = false;
  ctx.fillStyle = "#1b1b1f";
  ctx.fillRect(0, 0, c.width, c.height);
  const tiles = view === "tile" ? 3 : 1;
  const [iw, ih] = (img === mapImage && reduced && sourceSize()) || [img.width, img.height];  // a reduced preview fills the full map's place
  const fit = Math.min(c.width / (iw * tiles), c.height / (ih * tiles));
  const s = zoom.scale || fit;
  const w = iw * s, h = ih * s;
  const x0 = (c.width - w * tiles) / 2 + zoom.x, y0 = (c.height - h * tiles) / 2 + zoom.y;
  const mode = img === mapImage ? compareMode() : "off";  // A/B applies to the map and its tiling
  const paint = (im) => { for (let i = 0; i < tiles; i++) for (let j = 0; j < tiles; j++) ctx.drawImage(im, x0 + i * w, y0 + j * h, w, h); };
  paint(mode === "a" ? compareA.image : img);
  if (mode === "split") {
    ctx.save();
    ctx.beginPath();
    ctx.rect(0, 0, Math.round(c.width / 2), c.height);
    ctx.clip();
    ctx.fillStyle = "#1b1b1f";
    ctx.fillRect(0, 0, c.width, c.height);
    paint(compareA.image);
    ctx.restore();
    compareMarks(ctx, c.width, c.height);
  }
  $("zoom_v").textContent = `${(s * 100).toFixed(s < 1 ? 1 : 0)} %`;
  const what = { map: "The normal map as stored (RGB = XYZ · 0.5 + 0.5)", height: "The height the map is made from",
                 ao: "Ambient occlusion of the same relief (white: the whole sky seen)",
                 curvature: "Curvature of the same relief (mid-grey flat, light bumps, dark hollows)",
                 roughness: "A roughness estimate of the same relief (black smooth, white rough; the base where flat)",
                 tile: "The map tiled 3×3: seams show where the edges do not match",
                 baked: `The bake's ${$("baked_map").value.replace("_", " ")} map (normalkit bake; 8-bit to look at)` }[view];
  $("flat_caption").textContent = `${what}; ${iw}×${ih} texels` + (iw !== img.width ? ` (a ${img.width}×${img.height} preview while the control moves).` : ".")
    + compareCaption(mode);
}

function compareMarks(ctx, w, h) {  // the divider and the two letters over a split 2D view
  ctx.fillStyle = "#ffffff";
  ctx.fillRect(Math.round(w / 2) - 1, 0, 2, h);
  ctx.font = "bold 16px sans-serif";
  ctx.fillText("A", 10, 22);
  ctx.fillText("B", Math.round(w / 2) + 10, 22);
}

function compareCaption(mode) {
  if (mode === "off") return "";
  const diff = optionDiff(compareA.options, snapshot());
  return mode === "a" ? ` Showing A (${diff}).` : ` Left: A, right: B (the current options); ${diff}.`;
}

// ------------------------------------------------------------------ 3D and the lit plane (WebGL2)
// World units per unit of height: the relief the normal map shows is heightTexels * h texels, a texel is
// 1 / (width * UV scale) of the UV square, and the mesh has worldPerUv world units per UV unit (the square
// root of its area over its UV area); times the Displacement slider's factor (0: off).
function displacementScale(uvScale) {
  const size = sourceSize();
  if (!displacing() || !size || !viewer || !viewer.mesh) return 0;
  return Number($("displacement").value) * heightTexels * viewer.mesh.worldPerUv / (size[0] * uvScale);
}

function lightVector() {
  const a = ($("azimuth").value * Math.PI) / 180, e = ($("elevation").value * Math.PI) / 180;
  return [Math.sin(a) * Math.cos(e), Math.sin(e), Math.cos(a) * Math.cos(e)];
}

function settings() {
  const a = (camera.azimuth * Math.PI) / 180, e = (camera.elevation * Math.PI) / 180;
  const t = camera.target;
  const eye = [t[0] + camera.distance * Math.sin(a) * Math.cos(e), t[1] + camera.distance * Math.sin(e),
               t[2] + camera.distance * Math.cos(a) * Math.cos(e)];
  const k = Number($("intensity").value);
  const uv = Number($("uv_scale").value) || 1;
  return { eye, target: t, fov: camera.fov, lights: [{ position: [...lightVector(), 0], color: [k, k, k] }],
           ambient: 0.05, specular: Number($("specular").value), shininess: 48, shading: $("shading").value,
           frame: $("frame").value, debug: $("debug").value, uvScale: [uv, uv], yFlip: !fileMap && $("y").value === "directx",
           ignoreW: $("ignore_w").checked, lighting: $("lighting").value, metallic: Number($("metallic").value),
           roughness: Number($("roughness").value), energyCompensation: $("energy").checked,
           displacement: displacementScale(uv),
           specularAa: $("specular_aa").checked,
           ...window.studio.overrides };
}

async function draw() {
  if (view === "3d" || view === "lit") return draw3d();
  draw2d();
}

// The 3D view draws at half resolution while something moves (the view, or a slider of the map) and at full
// resolution 150 ms after it stops.
function settleSoon() { clearTimeout(idleTimer); idleTimer = setTimeout(() => { moving = false; draw(); }, 150); }

function caption(id, text) {  // a caption changed only when its text does: no layout on every frame of an orbit
  const el = $(id);
  if (el.textContent !== text) el.textContent = text;
}

async function draw3d() {
  if (!viewer || !viewer.mesh) return;
  if (textureStale && (fileMap || mapImage) && !bakeActive) {
    viewer.setTexture("normal", fileMap ? fileMap.image : mapImage);
    textureStale = false;
  }
  if (compareA.image && !viewer.textures.normalA) viewer.setTexture("normalA", compareA.image);  // kept before 3D opened
  if (displacing() && !heightImage) return refresh();  // the height first (drawn when it comes)
  if (heightStale && heightImage) { viewer.setTexture("height", heightImage); heightStale = false; }
  if (albedoFor !== $("image").value && !bakeActive) await loadAlbedo();
  const c = $("gl");
  const box = $("gl_box").getBoundingClientRect();  // the canvas fills its box; its pixels follow the box
  const scale = moving ? 0.5 : 1;  // half resolution while the view moves, full when it stops
  let w = Math.max(64, Math.floor(box.width * scale)), h = Math.max(64, Math.floor(box.height * scale));
  if (window.studio.fixedSize) [w, h] = window.studio.fixedSize;
  if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
  const s = settings();
  if (view === "lit") {  // the wipe across the plane (not the canvas): vertex normals left of it, the map right
    const [lo, hi] = viewer.screenSpanX(s);
    const x = lo + Number($("wipe").value) * (hi - lo);
    await viewer.draw({ ...s, shading: "vertex", scissor: [0, x] });
    await viewer.draw({ ...s, scissor: [x, 1] }, { clear: false });
    viewer.divider(x);
    caption("gl_caption", "Left of the wipe: the plane lit with its surface normal only. Right: with the map. Drag the light with alt-drag or the sliders.");
  } else if (compareMode() !== "off" && !bakeActive) {  // A/B: A's map left of the middle (or everywhere), B's right
    const a = { ...s, normalSlot: "normalA" };
    if (compareMode() === "a") await viewer.draw(a);
    else {
      await viewer.draw({ ...a, scissor: [0, 0.5] });
      await viewer.draw({ ...s, scissor: [0.5, 1] }, { clear: false });
      viewer.divider(0.5);
    }
    caption("gl_caption", `${viewer.mesh.name}:` + compareCaption(compareMode()));
  } else {
    const parts = ownParts();
    await viewer.draw(parts ? { ...s, parts } : s);
    const factors = parts ? "the materials' own factors" : `metallic ${s.metallic}, roughness ${s.roughness}`;
    const lit = s.lighting === "pbr" ? `PBR (${factors}, studio environment)` : "Blinn-Phong";
    caption("gl_caption", `${viewer.mesh.name}: ${viewer.mesh.triangles} triangles, ${lit}, ${s.shading}, frame ${s.frame}` +
      (s.debug ? `, showing ${$("debug").selectedOptions[0].textContent}` : "") + (s.ignoreW ? ", w ignored" : "") +
      (parts ? `, materials: ${$("materials").selectedOptions[0].textContent}` : "") +
      (fileMap ? `, normal map: ${fileMap.name}` : "") +
      (s.displacement > 0 ? `, displaced by up to ${s.displacement.toPrecision(3)} (radius 1)` : ""));
  }
}

function lightingControls() {  // the sliders that mean something for the chosen lighting
  const pbr = $("lighting").value === "pbr";
  $("specular").disabled = pbr;
  $("metallic").disabled = $("roughness").disabled = $("energy").disabled = $("specular_aa").disabled = !pbr;
  const own = !$("materials").disabled && $("materials").value !== "generated";  // a model's own factors and UVs
  if (own) $("metallic").disabled = $("roughness").disabled = true;
  $("uv_scale").disabled = own;
}

let userMesh = null;  // the user's model (its payload), listed in the Mesh dropdown once loaded
let modelParts = null;  // its parts, each with its material's factors and GL textures ("the model's own")
let modelTextures = [];

// The model's materials as the 3D view draws them: the file's images decoded by the browser (as stored: PNG
// or JPEG; the server re-encodes others as PNG), colour textures sRGB, data textures linear, as `render` reads
// them. Parts without a material get glTF's default (white, metallic 1, roughness 1).
async function modelMaterials(payload) {
  for (const tx of modelTextures) viewer.gl.deleteTexture(tx);
  modelTextures = [];
  if (!payload.parts || !payload.materials) return null;
  const images = await Promise.all((payload.images || []).map((im) => im && createImageBitmap(
    new Blob([base64Bytes(im.data)], { type: im.mime }), { colorSpaceConversion: "none", premultiplyAlpha: "none" })));
  const made = new Map();
  const tex = (i, srgb) => {
    if (i === null || i === undefined || !images[i]) return null;
    const key = `${i}:${srgb}`;
    if (!made.has(key)) { const tx = viewer.makeTexture(images[i], srgb); made.set(key, tx); modelTextures.push(tx); }
    return made.get(key);
  };
  const mats = payload.materials.map((m) => ({
    baseColor: m.base_color, metallic: m.metallic, roughness: m.roughness, normalScale: m.normal_scale,
    occlusionStrength: m.occlusion_strength, emissive: m.emissive, alphaMode: m.alpha_mode, alphaCutoff: m.alpha_cutoff,
    doubleSided: m.double_sided,
    textures: { base: tex(m.textures.base, true), normal: tex(m.textures.normal, false),
                metallicRoughness: tex(m.textures.metallic_roughness, false), occlusion: tex(m.textures.occlusion, false),
                emissive: tex(m.textures.emissive, true) } }));
  const fallback = { baseColor: [1, 1, 1, 1], metallic: 1, roughness: 1, textures: {} };
  return payload.parts.map((q) => ({ first: q.first, count: q.count, material: q.material === null ? fallback : mats[q.material] }));
}

function ownParts() {  // the parts to draw for the Materials choice, or null (the generated map on the whole mesh)
  const mode = $("materials").value;
  if (mode === "generated" || !modelParts || $("mesh").value !== "user" || bakeActive) return null;
  if (mode === "own") return modelParts;
  return modelParts.map((q) => ({ ...q, material: { ...q.material, normalScale: 1,
                                                    textures: { ...q.material.textures, normal: viewer.textures.normal } } }));
}

let meshLoads = 0;  // the mesh chosen last wins, whichever request answers first

async function loadMesh(name) {
  const mine = ++meshLoads;
  const bake = name === "bake" && view === "3d";
  let mesh, normal, base;
  if (bake) {  // the low-poly with the maps baked for it, at its own UVs (UV scale 1)
    mesh = await (await api("/api/bake/mesh")).json();
    normal = await bakedImage("normal");
    base = state.bake.maps.includes("albedo") ? await bakedImage("albedo") : grey();
  } else if (name === "user" && userMesh) mesh = userMesh;
  else mesh = await (await api(`/api/mesh/${name === "bake" ? "sphere" : name}`)).json();
  if (mine !== meshLoads) return;  // another mesh was chosen while this one loaded
  const wasBake = bakeActive;
  bakeActive = bake;
  if (wasBake && !bakeActive) { textureStale = true; albedoFor = null; }  // the generated map and colour again
  viewer.setMesh(mesh);
  if (bakeActive) {
    viewer.setTexture("normal", normal);
    viewer.setTexture("base", base);
    $("uv_scale").value = "1";
  }
  $("materials").disabled = !(name === "user" && modelParts);
  lightingControls();
  await draw();
}

function grey() {  // a light grey colour texture, for a bake without albedo
  const c = make("canvas", { width: 1, height: 1 });
  const ctx = c.getContext("2d");
  ctx.fillStyle = "#b4b4b4";
  ctx.fillRect(0, 0, 1, 1);
  return c;
}

function setView(v) {
  view = v;
  for (const b of document.querySelectorAll('[role="tab"]')) b.setAttribute("aria-selected", String(b.dataset.view === v));
  const gl = v === "3d" || v === "lit";
  $("gl_view").hidden = !gl;
  $("flat_view").hidden = gl;
  $("wipe").hidden = v !== "lit";
  $("gl_controls").hidden = !gl;
  $("stage").classList.toggle("gl", gl);
  if (v === "lit") { camera.azimuth = 0; camera.elevation = 0; camera.distance = 3.2; return loadMesh("plane"); }
  if (v === "3d") return loadMesh($("mesh").value);
  $("baked_map").hidden = v !== "baked";
  if (v === "baked") return bakedImage($("baked_map").value).then(draw2d).catch((e) => showError(e));
  return (v === "height" && !heightImage) || (v in surfaces && !surfaces[v]) ? refresh() : draw();
}

function imageChosen() {  // a new source: its height is made again; only an upload can be removed
  heightImage = null;
  const im = state.images.find((i) => i.id === $("image").value);
  $("remove_image").disabled = !(im && im.upload);
  return refresh();
}

// ------------------------------------------------------------------ uploads (file, drop, paste)
async function upload(file) {
  try {
    const r = await api("/api/images?" + new URLSearchParams({ name: file.name || "pasted.png" }),
                        { method: "POST", body: file, headers: { "X-Normalkit-Token": TOKEN } });
    const im = await r.json();
    await loadState(im.id);
    say(`loaded ${im.name}, ${im.width}×${im.height}`);
    await imageChosen();
  } catch (e) { say(e.message, true); }
}

let checked = null;  // the last map given to "Check a map", for "Convert"

async function convert() {
  if (!checked) return;
  const q = new URLSearchParams({ name: checked.name, to: $("conv_to").value, bits: $("conv_bits").value,
                                  renormalize: $("conv_renorm").checked ? "1" : "0" });
  if ($("conv_from").value) q.set("source_y", $("conv_from").value);
  try {
    const r = await api("/api/convert?" + q, { method: "POST", body: checked, headers: { "X-Normalkit-Token": TOKEN } });
    const name = (r.headers.get("content-disposition") || "").match(/filename="([^"]+)"/)?.[1] || "converted.png";
    const a = document.createElement("a");
    a.href = URL.createObjectURL(await r.blob());
    a.download = name;
    a.click();
    const warning = r.headers.get("x-normalkit-warning");
    say(warning ? `saved ${name}; warning: ${warning}` : `saved ${name}`, !!warning);
  } catch (e) { say(e.message, true); }
}

let fileMap = null;  // an existing normal map the 3D view shows instead of the generated one: {name, image}

async function showChecked() {  // the checked map in the 3D view (as `convert --to opengl` writes it), or back
  if (fileMap) {
    fileMap = null;
    textureStale = true;
    $("show_checked").textContent = "Show it in 3D";
    say("the 3D view shows the generated map");
    return draw();
  }
  if (!checked) return;
  const q = new URLSearchParams({ name: checked.name, to: "opengl", bits: "8" });
  if ($("conv_from").value) q.set("source_y", $("conv_from").value);
  try {
    busy(+1);
    const r = await api("/api/convert?" + q, { method: "POST", body: checked, headers: { "X-Normalkit-Token": TOKEN } });
    fileMap = { name: checked.name, image: await bitmap(r) };
    textureStale = true;
    $("show_checked").textContent = "Show the generated map";
    if (view !== "3d") await setView("3d"); else await draw();
    const warning = r.headers.get("x-normalkit-warning");
    say(`the 3D view shows ${checked.name}, read as ${$("conv_from").value || "its tag, else opengl"}` +
        (warning ? `; warning: ${warning}` : ""), !!warning);
  } catch (e) { say(e.message, true); } finally { busy(-1); }
}

async function check(file) {
  checked = file;
  $("convert").disabled = $("show_checked").disabled = false;
  try {
    const r = await api("/api/check?" + new URLSearchParams({ name: file.name }),
                        { method: "POST", body: file, headers: { "X-Normalkit-Token": TOKEN } });
    const rep = await r.json();
    const table = make("table");
    for (const [k, v] of Object.entries(rep)) {
      const row = table.insertRow();
      row.insertCell().textContent = k.replaceAll("_", " ");
      row.insertCell().textContent = typeof v === "number" ? String(Math.round(v * 1000) / 1000)
        : typeof v === "object" && v !== null ? Object.entries(v).map(([a, b]) => `${a.replaceAll("_", " ")} ${typeof b === "number" ? Math.round(b * 1000) / 1000 : b}`).join(", ")
        : String(v);
    }
    $("check_report").replaceChildren(table);
    say(`checked ${file.name}`);
  } catch (e) { $("check_report").textContent = e.message; say(e.message, true); }
}

// ------------------------------------------------------------------ events
function wire() {
  for (const o of OPTIONS) {
    $(o.name).addEventListener("input", () => {
      if (isSlider(o)) $(o.name + "_n").value = $(o.name).value;
      if (o.name === "y") draw();  // the 3D view reads the map in its convention
      if (isSlider(o) && view === "3d") { moving = true; settleSoon(); }
      if (isSlider(o)) refreshLive(); else refresh();
    });
    if (isSlider(o)) $(o.name + "_n").addEventListener("input", () => { $(o.name).value = $(o.name + "_n").value; refresh(); });
    $(o.name).addEventListener("change", record);
    if (isSlider(o)) $(o.name).addEventListener("change", controlRests);
    if (isSlider(o)) $(o.name + "_n").addEventListener("change", record);
  }
  $("reset").addEventListener("click", () => { resetOptions(); record(); refresh(); });
  $("keep_a").addEventListener("click", keepA);
  $("show_checked").addEventListener("click", showChecked);
  $("swap_ab").addEventListener("click", swapAB);
  $("compare").addEventListener("input", () => draw());
  document.addEventListener("keydown", (e) => {
    if (!(e.ctrlKey || e.metaKey) || e.key.toLowerCase() !== "z") return;
    if (e.target.matches && e.target.matches("textarea, input[type=text]")) return;  // the box's own undo
    e.preventDefault();
    if (e.shiftKey) redo(); else undo();
  });
  $("image").addEventListener("change", imageChosen);
  $("remove_image").addEventListener("click", async () => {
    try {
      await api(`/api/images/${encodeURIComponent($("image").value)}`, { method: "DELETE" });
      await loadState();
      imageChosen();
    } catch (e) { say(e.message, true); }
  });
  $("file").addEventListener("change", () => {  // emptied after: choosing the same file again is a change too
    const f = $("file").files[0];
    $("file").value = "";
    if (f) upload(f);
  });
  $("check_file").addEventListener("change", () => $("check_file").files[0] && check($("check_file").files[0]));
  document.addEventListener("dragover", (e) => e.preventDefault());
  document.addEventListener("drop", (e) => { e.preventDefault(); const f = e.dataTransfer.files[0]; if (f) upload(f); });
  document.addEventListener("paste", (e) => {
    const f = [...(e.clipboardData?.files || [])][0];
    if (f) upload(f);
  });
  for (const b of document.querySelectorAll('[role="tab"]')) b.addEventListener("click", () => setView(b.dataset.view));
  for (const id of ["shading", "frame", "debug", "uv_scale", "elevation", "azimuth", "intensity", "specular",
                    "ignore_w", "wipe", "lighting", "metallic", "roughness", "energy", "specular_aa", "materials", "displacement"]) $(id).addEventListener("input", () => draw());
  $("lighting").addEventListener("input", lightingControls);
  $("materials").addEventListener("input", lightingControls);
  $("mesh").addEventListener("change", () => loadMesh($("mesh").value));
  $("baked_map").addEventListener("change", () => bakedImage($("baked_map").value).then(draw2d).catch((e) => showError(e)));
  $("mesh_file").addEventListener("change", async () => {
    const f = $("mesh_file").files[0];
    if (!f) return;
    try {
      busy(+1);
      const r = await api("/api/mesh?" + new URLSearchParams({ name: f.name }),
                          { method: "POST", body: f, headers: { "X-Normalkit-Token": TOKEN } });
      userMesh = await r.json();
      modelParts = await modelMaterials(userMesh);
      let opt = [...$("mesh").options].find((o) => o.value === "user");
      if (!opt) { opt = make("option", { value: "user" }); $("mesh").append(opt); }
      opt.textContent = `${f.name} (your model)`;
      $("mesh").value = "user";
      if (view !== "3d") await setView("3d");
      await loadMesh("user");
      const notes = (userMesh.notes || []).map((n) => `; ${n}`).join("");
      say((userMesh.tangents === "file" ? `${f.name}: its own tangents (from the file)`
        : `${f.name}: tangents by MikkTSpace, as normalkit tangents computes them`) +
          `; ${userMesh.materials.length} material(s): choose Materials to see them` + notes);
    } catch (e) { say(e.message, true); } finally { busy(-1); }
  });
  $("format").addEventListener("input", () => { formatBits(); updateCommand(); });
  $("map").addEventListener("input", () => { formatBits(); updateCommand(); });
  $("bits").addEventListener("input", updateCommand);
  $("copy").addEventListener("click", () => navigator.clipboard?.writeText($("command").value));
  $("download").addEventListener("click", download);
  $("convert").addEventListener("click", convert);
  $("save_preset").addEventListener("click", () => {
    const o = Object.fromEntries(OPTIONS.map((x) => [x.name, x.kind === "switch" ? $(x.name).checked : $(x.name).value]));
    const a = document.createElement("a");
    a.href = URL.createObjectURL(new Blob([JSON.stringify(o, null, 1)], { type: "application/json" }));
    a.download = "normalkit-preset.json";
    a.click();
  });
  $("load_preset").addEventListener("change", async () => {
    try {
      const o = JSON.parse(await $("load_preset").files[0].text());
      for (const x of OPTIONS) {
        if (!(x.name in o)) continue;
        setValue(x, o[x.name]);
      }
      record();
      refresh();
    } catch (e) { say(`preset: ${e.message}`, true); }
  });
  // 2D zoom and pan
  const pan = $("pan");
  pan.addEventListener("wheel", (e) => {
    e.preventDefault();
    const img = mapImage; if (!img) return;
    const c = $("flat");
    const [iw, ih] = sourceSize() || [img.width, img.height];
    const fit = Math.min(c.width / iw, c.height / ih);
    zoom.scale = Math.min(32, Math.max(0.05, (zoom.scale || fit) * (e.deltaY < 0 ? 1.25 : 0.8)));
    draw2d();
  }, { passive: false });
  let drag = null;
  pan.addEventListener("pointerdown", (e) => { drag = [e.clientX - zoom.x, e.clientY - zoom.y]; pan.setPointerCapture(e.pointerId); });
  pan.addEventListener("pointermove", (e) => { if (drag) { zoom.x = e.clientX - drag[0]; zoom.y = e.clientY - drag[1]; draw2d(); } });
  pan.addEventListener("pointerup", () => { drag = null; });
  pan.addEventListener("keydown", (e) => {
    const step = 40, keys = { ArrowLeft: [step, 0], ArrowRight: [-step, 0], ArrowUp: [0, step], ArrowDown: [0, -step] };
    if (keys[e.key]) { zoom.x += keys[e.key][0]; zoom.y += keys[e.key][1]; draw2d(); e.preventDefault(); }
    if (e.key === "+" || e.key === "-") { zoom.scale = (zoom.scale || 1) * (e.key === "+" ? 1.25 : 0.8); draw2d(); }
  });
  $("zoom_fit").addEventListener("click", () => { zoom = { scale: 0, x: 0, y: 0 }; draw2d(); });
  $("zoom_1").addEventListener("click", () => { zoom.scale = 1 / (window.devicePixelRatio || 1); draw2d(); });
  window.addEventListener("resize", () => draw());
  // 3D: orbit, pan, zoom, move the light (mouse, touch and pen through pointer events)
  const c = $("gl");
  let last = null;
  const settle = settleSoon;
  c.addEventListener("contextmenu", (e) => e.preventDefault());
  c.addEventListener("pointerdown", (e) => { last = [e.clientX, e.clientY, e.button, e.shiftKey, e.altKey]; c.setPointerCapture(e.pointerId); });
  c.addEventListener("pointermove", (e) => {
    if (!last) return;
    const dx = e.clientX - last[0], dy = e.clientY - last[1];
    last[0] = e.clientX; last[1] = e.clientY;
    moving = true;
    if (last[4]) {  // alt-drag: the light follows
      $("azimuth").value = String(((Number($("azimuth").value) + dx * 0.5 + 540) % 360) - 180);
      $("elevation").value = String(Math.min(90, Math.max(0, Number($("elevation").value) - dy * 0.5)));
    } else if (last[2] === 2 || last[3]) {  // pan
      const k = camera.distance * 0.0015;
      const a = (camera.azimuth * Math.PI) / 180;
      camera.target = [camera.target[0] - dx * k * Math.cos(a), camera.target[1] + dy * k, camera.target[2] + dx * k * Math.sin(a)];
    } else {
      camera.azimuth -= dx * 0.4;
      camera.elevation = Math.min(89, Math.max(-89, camera.elevation + dy * 0.4));
    }
    draw(); settle();
  });
  c.addEventListener("pointerup", () => { last = null; });
  c.addEventListener("wheel", (e) => { e.preventDefault(); camera.distance = Math.min(20, Math.max(1.2, camera.distance * (e.deltaY < 0 ? 0.9 : 1.1))); moving = true; draw(); settle(); }, { passive: false });
  c.addEventListener("keydown", (e) => {
    const keys = { ArrowLeft: [-5, 0], ArrowRight: [5, 0], ArrowUp: [0, 5], ArrowDown: [0, -5] };
    if (keys[e.key]) { camera.azimuth += keys[e.key][0]; camera.elevation = Math.min(89, Math.max(-89, camera.elevation + keys[e.key][1])); draw(); e.preventDefault(); }
  });
}

async function download() {
  const q = query({ format: $("format").value, bits: $("bits").value, map: $("map").value });
  const bar = $("progress");
  bar.hidden = false;
  bar.removeAttribute("value");
  try {
    busy(+1);
    const r = await api("/api/download?" + q);
    const total = Number(r.headers.get("content-length")) || 0;
    const reader = r.body.getReader();
    const parts = [];
    let got = 0;
    for (;;) {
      const { done, value } = await reader.read();
      if (done) break;
      parts.push(value); got += value.length;
      if (total) { bar.max = total; bar.value = got; }
    }
    const name = (r.headers.get("content-disposition") || "").match(/filename="([^"]+)"/)?.[1] || "normal.png";
    const a = document.createElement("a");
    a.href = URL.createObjectURL(new Blob(parts));
    a.download = name;
    a.click();
    say(`saved ${name}`);
  } catch (e) { showError(e, "bits"); } finally { busy(-1); }
  bar.hidden = true;
}

// For tests and for the curious: the camera, the settings of a frame, and a way to draw one.
window.studio = { camera, settings, draw, fixedSize: null, overrides: {}, refresh, undo, redo, model: () => userMesh };

async function main() {
  await loadState();
  setUp();
  wire();
  try { viewer = new Viewer($("gl")); } catch (e) { say(e.message, true); }
  if (viewer) {
    try { viewer.setEnvironment(await (await api("/api/environment")).json()); } catch (e) { say(`environment: ${e.message}`, true); }
  }
  lightingControls();
  record();
  await setView("3d");
  await imageChosen();
  document.body.dataset.ready = "1";
}

main().catch((e) => say(e.message, true));
