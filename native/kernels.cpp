// normalkit's compiled kernels (issue 28): built with the package by scikit-build-core, bound with nanobind.
//
// The same bytes on every CPU: float32 arithmetic in the order the Python reference states it, no fast-math,
// no FMA contraction (CMakeLists.txt sets -ffp-contract=off), no -march=native. The kernels hold no GIL and read
// and write only inside the arrays they are given (shapes are checked here, before any loop).
//
// What is here so far: normals from height (normalkit.generate._kernels) and quantisation / renormalisation
// (normalkit._quantize). Each kernel's Python twin is its specification (tests/test_native.py compares them).

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace nb = nanobind;

namespace {

// ------------------------------------------------------------------ threads
// set_threads(n), for the calling thread's kernel calls (as numba's set_num_threads is); 0: NORMALKIT_THREADS,
// else the CPU count
thread_local int chosen_threads = 0;

int thread_count() {
    if (chosen_threads > 0) return chosen_threads;
    if (const char *env = std::getenv("NORMALKIT_THREADS")) {
        int n = std::atoi(env);
        if (n > 0) return n;
    }
    unsigned n = std::thread::hardware_concurrency();
    return n == 0 ? 1 : static_cast<int>(n);
}

// Calls fn(block) for block in [0, blocks) on up to thread_count() threads; each block is one thread's at a time.
template <class F>
void parallel_blocks(int64_t blocks, F &&fn) {
    int threads = static_cast<int>(std::min<int64_t>(thread_count(), blocks));
    if (threads <= 1) {
        for (int64_t b = 0; b < blocks; ++b) fn(b);
        return;
    }
    std::atomic<int64_t> next{0};
    auto work = [&]() {
        for (int64_t b; (b = next.fetch_add(1)) < blocks;) fn(b);
    };
    std::vector<std::thread> pool;
    pool.reserve(threads - 1);
    for (int t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
    for (auto &t : pool) t.join();
}

// ------------------------------------------------------------------ quantisation (normalkit._quantize)
inline float tpdf_noise(int64_t seed, int64_t y, int64_t x, int64_t c) {
    uint64_t k = (static_cast<uint64_t>(seed) * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(y) * 0x85EBCA6Bull +
                  static_cast<uint64_t>(x) * 0xC2B2AE35ull + static_cast<uint64_t>(c) * 0x27D4EB2Full) &
                 0xFFFFFFFFull;
    float u = 0.0f;
    for (int i = 0; i < 2; ++i) {  // two lowbias32 hashes, subtracted
        float sign = i == 0 ? 1.0f : -1.0f;
        k ^= k >> 16;
        k = (k * 0x7FEB352Dull) & 0xFFFFFFFFull;
        k ^= k >> 15;
        k = (k * 0x846CA68Bull) & 0xFFFFFFFFull;
        k ^= k >> 16;
        u += sign * static_cast<float>(k) * (1.0f / 4294967296.0f);
    }
    return u;
}

// One row of vectors vals (w x 3, float32) into out row y (w x channels): as is when maxv == 0, else quantised
// with round half up, clipped to [0, maxv]; seed < 0: no dither; flip >= 0: that channel stored flipped.
template <class T>
void store_row(const float *vals, int64_t w, int64_t c, int64_t y, double maxv, int64_t seed, int64_t flip, T *out,
               int64_t out_channels) {
    if (maxv == 0.0) {
        for (int64_t x = 0; x < w; ++x)
            for (int64_t k = 0; k < c; ++k) out[x * out_channels + k] = static_cast<T>(vals[x * c + k]);
        if (flip >= 0)
            for (int64_t x = 0; x < w; ++x) out[x * out_channels + flip] = static_cast<T>(-vals[x * c + flip]);
        return;
    }
    const float half = 0.5f, m = static_cast<float>(maxv), zero = 0.0f;
    if (seed < 0) {  // the cast truncates, which is floor for v >= 0
        for (int64_t x = 0; x < w; ++x)
            for (int64_t k = 0; k < c; ++k) {
                float v = (vals[x * c + k] * half + half) * m + half;
                out[x * out_channels + k] = static_cast<T>(std::min(std::max(v, zero), m));
            }
    } else {
        for (int64_t x = 0; x < w; ++x)
            for (int64_t k = 0; k < c; ++k) {
                float v = std::floor((vals[x * c + k] * half + half) * m + half + tpdf_noise(seed, y, x, k));
                out[x * out_channels + k] = static_cast<T>(std::min(std::max(v, zero), m));
            }
    }
    if (flip >= 0)  // in the integer domain: exactly invertible
        for (int64_t x = 0; x < w; ++x)
            out[x * out_channels + flip] = static_cast<T>(m - static_cast<float>(out[x * out_channels + flip]));
}

using F32Map = nb::ndarray<const float, nb::ndim<3>, nb::c_contig, nb::device::cpu>;

template <class T>
void encode_typed(const float *n, int64_t h, int64_t w, int64_t c, double maxv, int64_t seed, int64_t flip, T *out) {
    nb::gil_scoped_release nogil;
    parallel_blocks(h, [&](int64_t y) { store_row(n + y * w * c, w, c, y, maxv, seed, flip, out + y * w * c, c); });
}

void encode(F32Map n, double maxv, int64_t seed, int64_t flip, nb::ndarray<nb::ndim<3>, nb::c_contig> out) {
    int64_t h = n.shape(0), w = n.shape(1), c = n.shape(2);
    if (out.shape(0) != static_cast<size_t>(h) || out.shape(1) != static_cast<size_t>(w) ||
        out.shape(2) != static_cast<size_t>(c))
        throw std::invalid_argument("encode: out's shape differs from the vectors'");
    if (flip >= c) throw std::invalid_argument("encode: flip is not a channel");
    if (out.dtype() == nb::dtype<uint8_t>())
        encode_typed(n.data(), h, w, c, maxv, seed, flip, static_cast<uint8_t *>(out.data()));
    else if (out.dtype() == nb::dtype<uint16_t>())
        encode_typed(n.data(), h, w, c, maxv, seed, flip, static_cast<uint16_t *>(out.data()));
    else
        throw std::invalid_argument("encode: out must be uint8 or uint16");
}

void renormalize(F32Map n, nb::ndarray<float, nb::ndim<3>, nb::c_contig, nb::device::cpu> out) {
    int64_t h = n.shape(0), w = n.shape(1);
    if (n.shape(2) != 3 || out.shape(0) != n.shape(0) || out.shape(1) != n.shape(1) || out.shape(2) != 3)
        throw std::invalid_argument("renormalize: expected (H, W, 3) float32 arrays of one shape");
    const float *src = n.data();
    float *dst = out.data();
    nb::gil_scoped_release nogil;
    parallel_blocks(h, [&](int64_t yy) {
        const float tiny = 1e-12f;
        for (int64_t xx = 0; xx < w; ++xx) {
            const float *p = src + (yy * w + xx) * 3;
            float *q = dst + (yy * w + xx) * 3;
            float a = p[0], b = p[1], c = p[2];
            float length = std::sqrt(a * a + b * b + c * c);
            if (!std::isfinite(length)) {
                double a64 = a, b64 = b, c64 = c;
                length = static_cast<float>(std::sqrt(a64 * a64 + b64 * b64 + c64 * c64));
            }
            if (length > tiny) {
                q[0] = a / length;
                q[1] = b / length;
                q[2] = c / length;
            } else {
                q[0] = 0.0f;
                q[1] = 0.0f;
                q[2] = 1.0f;
            }
        }
    });
}

// ------------------------------------------------------------------ normals from height (normalkit.generate._kernels)
struct Window {
    int64_t r, w, stride;
    std::vector<float> rows;  // 2r+1 window rows + 2 scratch rows, each w + 2r wide
    std::vector<float> gx, gy;
    Window(int64_t r_, int64_t w_) : r(r_), w(w_), stride(w_ + 2 * r_), rows((2 * r_ + 3) * (w_ + 2 * r_)), gx(w_), gy(w_) {}
    float *row(int64_t j) { return rows.data() + j * stride; }
};

// h * scale as the reference computes it: integer and float32 heights in float32, float64 in float64
template <class H>
inline float scaled(H v, float scale) {
    if constexpr (std::is_same_v<H, double>)
        return static_cast<float>(v * static_cast<double>(scale));
    else
        return static_cast<float>(v) * scale;
}

template <class H>
void fill_row(const H *h, int64_t w, int64_t yy, float scale, int64_t r, bool wrap, float *buf) {
    const H *src = h + yy * w;
    for (int64_t x = 0; x < w; ++x) buf[r + x] = scaled(src[x], scale);
    for (int64_t k = 1; k <= r; ++k) {
        if (wrap) {
            buf[r - k] = buf[r + ((w - k) % w + w) % w];
            buf[r + w - 1 + k] = buf[r + (k - 1) % w];
        } else {
            buf[r - k] = 2 * buf[r] - buf[r + k];
            buf[r + w - 1 + k] = 2 * buf[r + w - 1] - buf[r + w - 1 - k];
        }
    }
}

template <class H>
void gradient_row(const H *h, int64_t hh, int64_t w, int64_t y, float scale, bool wrap, const float *d, const float *s,
                  Window &win) {
    const int64_t r = win.r, wide = w + 2 * r;
    for (int64_t j = -r; j <= r; ++j) {
        int64_t yy = y + j;
        if (wrap)
            fill_row(h, w, ((yy % hh) + hh) % hh, scale, r, true, win.row(j + r));
        else if (0 <= yy && yy < hh)
            fill_row(h, w, yy, scale, r, false, win.row(j + r));
    }
    if (!wrap) {  // rows outside the image by point reflection about the edge row
        for (int64_t j = -r; j <= r; ++j) {
            int64_t yy = y + j, e, m;
            if (yy < 0) {
                e = -y;
                m = -yy - y;
            } else if (yy >= hh) {
                e = hh - 1 - y;
                m = 2 * (hh - 1) - yy - y;
            } else {
                continue;
            }
            float *dst = win.row(j + r);
            const float *er = win.row(e + r), *mr = win.row(m + r);
            for (int64_t x = 0; x < wide; ++x) dst[x] = 2 * er[x] - mr[x];
        }
    }
    float *vs = win.row(2 * r + 1), *vd = win.row(2 * r + 2);
    std::fill(vs, vs + wide, 0.0f);
    std::fill(vd, vd + wide, 0.0f);
    for (int64_t j = 0; j < 2 * r + 1; ++j) {
        const float sj = s[j], dj = d[j];
        const float *src = win.row(j);
        for (int64_t x = 0; x < wide; ++x) {
            vs[x] += sj * src[x];
            vd[x] += dj * src[x];
        }
    }
    float *gx = win.gx.data(), *gy = win.gy.data();
    std::fill(gx, gx + w, 0.0f);
    std::fill(gy, gy + w, 0.0f);
    for (int64_t i = 0; i < 2 * r + 1; ++i) {
        const float di = d[i], si = s[i];
        for (int64_t x = 0; x < w; ++x) {
            gx[x] += di * vs[x + i];
            gy[x] += si * vd[x + i];
        }
    }
}

template <class H, class T>
void normals_typed(const H *h, int64_t hh, int64_t w, float scale, bool wrap, const float *d, const float *s,
                   int64_t taps, double strength, int64_t flip, double min_z, double maxv, int64_t seed,
                   int64_t blocks, T *out, int64_t out_channels) {
    const int64_t r = taps / 2;
    blocks = std::min(hh, blocks);
    const float k = static_cast<float>(strength), ky = k, one = 1.0f;
    const bool clamp = min_z > 0;
    const float lim = clamp ? static_cast<float>(1.0 / (min_z * min_z) - 1.0) : 0.0f;
    nb::gil_scoped_release nogil;
    parallel_blocks(blocks, [&](int64_t b) {
        Window win(r, w);
        std::vector<float> vals(w * 3);
        for (int64_t y = b * hh / blocks; y < (b + 1) * hh / blocks; ++y) {
            gradient_row(h, hh, w, y, scale, wrap, d, s, win);
            const float *gx = win.gx.data(), *gy = win.gy.data();
            if (clamp) {  // limit the tilt so that n.z >= min_z
                for (int64_t x = 0; x < w; ++x) {
                    float nx = -k * gx[x], ny = ky * gy[x];
                    float q = nx * nx + ny * ny;
                    if (q > lim) {
                        float f = std::sqrt(lim / q);
                        nx *= f;
                        ny *= f;
                        q = lim;
                    }
                    float inv = one / std::sqrt(one + q);
                    vals[x * 3] = nx * inv;
                    vals[x * 3 + 1] = ny * inv;
                    vals[x * 3 + 2] = inv;
                }
            } else {  // (1 + nx^2) + ny^2: the reference's order, which the bytes depend on
                for (int64_t x = 0; x < w; ++x) {
                    float nx = -k * gx[x], ny = ky * gy[x];
                    float inv = one / std::sqrt(one + nx * nx + ny * ny);
                    vals[x * 3] = nx * inv;
                    vals[x * 3 + 1] = ny * inv;
                    vals[x * 3 + 2] = inv;
                }
            }
            store_row(vals.data(), w, 3, y, maxv, seed, flip, out + y * w * out_channels, out_channels);
        }
    });
}

using Taps = nb::ndarray<const float, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Any2 = nb::ndarray<nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Any3 = nb::ndarray<nb::ndim<3>, nb::c_contig, nb::device::cpu>;

void check_taps(Taps d, Taps s, int64_t hh, int64_t w) {
    if (d.shape(0) != s.shape(0) || d.shape(0) % 2 != 1)
        throw std::invalid_argument("kernel: derivative and smoothing taps must be of one odd length");
    if (static_cast<int64_t>(d.shape(0)) > std::min(hh, w))
        throw std::invalid_argument("height: smaller than the kernel");
}

template <class F>
void by_height_dtype(Any2 h, F &&fn) {
    if (h.dtype() == nb::dtype<uint8_t>()) fn(static_cast<const uint8_t *>(h.data()));
    else if (h.dtype() == nb::dtype<uint16_t>()) fn(static_cast<const uint16_t *>(h.data()));
    else if (h.dtype() == nb::dtype<float>()) fn(static_cast<const float *>(h.data()));
    else if (h.dtype() == nb::dtype<double>()) fn(static_cast<const double *>(h.data()));
    else throw std::invalid_argument("height: expected uint8, uint16, float32 or float64");
}

void normals(Any2 h, float scale, bool wrap, Taps d, Taps s, double strength, int64_t flip, double min_z,
             double maxv, int64_t seed, int64_t blocks, Any3 out) {
    const int64_t hh = h.shape(0), w = h.shape(1);
    check_taps(d, s, hh, w);
    if (out.shape(0) != h.shape(0) || out.shape(1) != h.shape(1) || (out.shape(2) != 3 && out.shape(2) != 4))
        throw std::invalid_argument("out: expected (H, W, 3) or (H, W, 4) of the height's size");
    if (blocks < 1) throw std::invalid_argument("blocks: expected at least 1");
    const int64_t oc = out.shape(2);
    by_height_dtype(h, [&](auto *hp) {
        if (out.dtype() == nb::dtype<float>())
            normals_typed(hp, hh, w, scale, wrap, d.data(), s.data(), d.shape(0), strength, flip, min_z, 0.0, seed,
                          blocks, static_cast<float *>(out.data()), oc);
        else if (out.dtype() == nb::dtype<uint8_t>())
            normals_typed(hp, hh, w, scale, wrap, d.data(), s.data(), d.shape(0), strength, flip, min_z, maxv, seed,
                          blocks, static_cast<uint8_t *>(out.data()), oc);
        else if (out.dtype() == nb::dtype<uint16_t>())
            normals_typed(hp, hh, w, scale, wrap, d.data(), s.data(), d.shape(0), strength, flip, min_z, maxv, seed,
                          blocks, static_cast<uint16_t *>(out.data()), oc);
        else
            throw std::invalid_argument("out: expected float32, uint8 or uint16");
    });
}

void gradient(nb::ndarray<const float, nb::ndim<2>, nb::c_contig, nb::device::cpu> h, float scale, bool wrap, Taps d,
              Taps s, float weight, int64_t blocks, nb::ndarray<float, nb::ndim<3>, nb::c_contig, nb::device::cpu> acc) {
    const int64_t hh = h.shape(0), w = h.shape(1);
    check_taps(d, s, hh, w);
    if (acc.shape(0) != h.shape(0) || acc.shape(1) != h.shape(1) || acc.shape(2) != 2)
        throw std::invalid_argument("acc: expected (H, W, 2) of the height's size");
    if (blocks < 1) throw std::invalid_argument("blocks: expected at least 1");
    const float *hp = h.data();
    float *ap = acc.data();
    const int64_t r = d.shape(0) / 2, bl = std::min(hh, blocks);
    const float *dp = d.data(), *sp = s.data();
    nb::gil_scoped_release nogil;
    parallel_blocks(bl, [&](int64_t b) {
        Window win(r, w);
        for (int64_t y = b * hh / bl; y < (b + 1) * hh / bl; ++y) {
            gradient_row(hp, hh, w, y, scale, wrap, dp, sp, win);
            for (int64_t x = 0; x < w; ++x) {
                ap[(y * w + x) * 2] += weight * win.gx[x];
                ap[(y * w + x) * 2 + 1] += weight * win.gy[x];
            }
        }
    });
}

// ------------------------------------------------------------------ BC5 (normalkit.maps._bc5's twin: tests/twins/bc5.py)
// The search, its order and its float64 / float32 arithmetic are the twin's, step for step (see its docstring).
namespace bc5 {

constexpr int WALK = 1, JOINT_WALK = 1;

inline void palette(int64_t e0, int64_t e1, int64_t *pal) {
    pal[0] = e0;
    pal[1] = e1;
    if (e0 > e1) {
        for (int i = 1; i < 7; ++i) pal[i + 1] = ((7 - i) * e0 + i * e1) / 7;  // non-negative: / is floor
    } else {
        for (int i = 1; i < 5; ++i) pal[i + 1] = ((5 - i) * e0 + i * e1) / 5;
        pal[6] = 0;
        pal[7] = 255;
    }
}

inline double cost(double d, double other, double power) {
    if (power == 2.0) return d * d;
    double s = d * d + other;
    return std::sqrt(s) * std::sqrt(std::sqrt(s));
}

inline int64_t clamp_round(double v, int64_t lo, int64_t hi) {
    return std::min<int64_t>(hi, std::max<int64_t>(lo, static_cast<int64_t>(std::floor(v + 0.5))));
}

inline double fit(const double *t, const double *other, int64_t e0, int64_t e1, double power, int64_t *pal,
                  int64_t *idx) {
    palette(e0, e1, pal);
    double total = 0.0;
    const bool ramp = e0 > e1;
    const double step = ramp ? 7.0 / static_cast<double>(e0 - e1) : 0.0;
    for (int k = 0; k < 16; ++k) {
        int64_t first = 0, last = 7;
        if (ramp) {
            int64_t j = std::min<int64_t>(7, std::max<int64_t>(0, static_cast<int64_t>(
                                                                    std::floor((e0 - t[k]) * step + 0.5))));
            first = std::max<int64_t>(0, j - 1);
            last = std::min<int64_t>(7, j + 1);
        }
        double best = 1e300;
        int64_t bi = 0;
        for (int64_t jj = first; jj <= last; ++jj) {
            int64_t i = ramp ? (jj == 0 ? 0 : (jj == 7 ? 1 : jj + 1)) : jj;
            double d = std::abs(static_cast<double>(pal[i]) - t[k]);
            if (d < best) {
                best = d;
                bi = i;
            }
        }
        total += cost(best, other[k], power);
        idx[k] = bi;
    }
    return total;
}

inline bool refit(const double *t, const int64_t *idx, int64_t &r0, int64_t &r1) {
    double a00 = 0.0, a01 = 0.0, a11 = 0.0, b0 = 0.0, b1 = 0.0;
    for (int k = 0; k < 16; ++k) {
        int64_t i = idx[k];
        double w = i == 0 ? 1.0 : (i == 1 ? 0.0 : static_cast<double>(8 - i) / 7.0);
        a00 += w * w;
        a01 += w * (1 - w);
        a11 += (1 - w) * (1 - w);
        b0 += w * t[k];
        b1 += (1 - w) * t[k];
    }
    double det = a00 * a11 - a01 * a01;
    if (std::abs(det) < 1e-9) {
        r0 = r1 = -1;
        return false;
    }
    double e0 = (b0 * a11 - b1 * a01) / det;
    double e1 = (b1 * a00 - b0 * a01) / det;
    r0 = clamp_round(e0, 0, 255);
    r1 = clamp_round(e1, 0, 255);
    return true;
}

struct Best {
    double cost;
    int64_t e0, e1;
};

inline void try_pair(const double *t, const double *other, double power, int64_t n0, int64_t n1, Best &b,
                     int64_t *pal, int64_t *idx, int64_t *best_idx) {
    if (n0 <= n1 || n0 > 255 || n1 < 0) return;
    double c = fit(t, other, n0, n1, power, pal, idx);
    if (c >= b.cost) return;
    std::copy(idx, idx + 16, best_idx);
    b = {c, n0, n1};
}

inline void walk(const double *t, const double *other, double power, Best &b, int64_t *pal, int64_t *idx,
                 int64_t *best_idx, int steps) {
    for (int s = 0; s < steps; ++s) {
        int64_t c0 = b.e0, c1 = b.e1;
        for (int d0 = -1; d0 < 2; ++d0)
            for (int d1 = -1; d1 < 2; ++d1)
                if (d0 != 0 || d1 != 0) try_pair(t, other, power, c0 + d0, c1 + d1, b, pal, idx, best_idx);
        if (b.e0 == c0 && b.e1 == c1) break;
    }
}

inline Best channel(const double *t, const double *other, double power, int quality, int64_t *pal, int64_t *idx,
                    int64_t *best_idx) {
    double lo = 255.0, hi = 0.0;
    for (int k = 0; k < 16; ++k) {
        lo = std::min(lo, t[k]);
        hi = std::max(hi, t[k]);
    }
    int64_t e1 = clamp_round(lo, 0, 255), e0 = clamp_round(hi, 0, 255);
    if (e0 <= e1) {
        for (int k = 0; k < 16; ++k) best_idx[k] = 0;
        return {fit(t, other, e1, e1, power, pal, best_idx), e1, e1};
    }
    Best b{fit(t, other, e0, e1, power, pal, best_idx), e0, e1};
    int rounds = quality == 0 ? 1 : 8;
    for (int r = 0; r < rounds; ++r) {
        int64_t r0, r1;
        refit(t, best_idx, r0, r1);
        if (r0 <= r1 || (r0 == b.e0 && r1 == b.e1)) break;
        double c = fit(t, other, r0, r1, power, pal, idx);
        if (c >= b.cost) break;
        b = {c, r0, r1};
        std::copy(idx, idx + 16, best_idx);
    }
    if (quality == 0 || (quality == 1 && hi - lo <= 7.0)) return b;
    if (quality == 1) {
        double span = hi - lo;
        for (int i = 0; i < 3; ++i)
            for (int j = 0; j < 3; ++j)
                if (i != 0 || j != 0)
                    try_pair(t, other, power, static_cast<int64_t>(std::floor(hi - i * span / 12 + 0.5)),
                             static_cast<int64_t>(std::floor(lo + j * span / 12 + 0.5)), b, pal, idx, best_idx);
        int64_t r0, r1;
        refit(t, best_idx, r0, r1);
        if (r0 != b.e0 || r1 != b.e1) try_pair(t, other, power, r0, r1, b, pal, idx, best_idx);
        walk(t, other, power, b, pal, idx, best_idx, WALK);
        return b;
    }
    int64_t reach = 2 + static_cast<int64_t>((hi - lo) / 8);
    for (int64_t n0 = std::max<int64_t>(1, e0 - reach); n0 <= std::min<int64_t>(255, e0 + 2); ++n0)
        for (int64_t n1 = std::max<int64_t>(0, e1 - 2); n1 <= std::min<int64_t>(254, e1 + reach); ++n1)
            try_pair(t, other, power, n0, n1, b, pal, idx, best_idx);
    return b;
}

inline void store(uint8_t *out, int64_t e0, int64_t e1, const int64_t *idx) {
    out[0] = static_cast<uint8_t>(e0);
    out[1] = static_cast<uint8_t>(e1);
    int64_t bits = 0;
    for (int k = 0; k < 16; ++k) bits |= idx[k] << (3 * k);
    for (int j = 0; j < 6; ++j) out[2 + j] = static_cast<uint8_t>((bits >> (8 * j)) & 0xFF);
}

inline double target(const float *n, int64_t hh, int64_t w, int64_t y, int64_t x, int c, bool flip) {
    double v = (static_cast<double>(n[(std::min(y, hh - 1) * w + std::min(x, w - 1)) * 3 + c]) + 1.0) * 127.5;
    v = std::min(255.0, std::max(0.0, v));
    return flip ? 255.0 - v : v;
}

inline float angle(const float *texel, int64_t gx, int64_t gy) {
    const float two = static_cast<float>(2.0 / 255.0), one = 1.0f;
    float x = static_cast<float>(gx) * two - one;
    float y = static_cast<float>(gy) * two - one;
    float z = std::sqrt(std::max(0.0f, one - x * x - y * y));
    float length = std::sqrt(x * x + y * y + z * z);
    if (length > 1e-12f) {
        x /= length;
        y /= length;
        z /= length;
    } else {
        x = 0.0f;
        y = 0.0f;
        z = one;
    }
    float d0 = texel[0] - x, d1 = texel[1] - y, d2 = texel[2] - z;
    float half = std::sqrt(d0 * d0 + d1 * d1 + d2 * d2) * 0.5f;
    float a = 2.0f * std::asin(std::min(half, one));
    return static_cast<float>(a * static_cast<float>(180.0 / 3.14159265358979323846));
}

}  // namespace bc5

void encode_bc5(F32Map n, bool flip, int quality, nb::ndarray<uint8_t, nb::ndim<1>, nb::c_contig, nb::device::cpu> out,
                nb::ndarray<float, nb::ndim<2>, nb::c_contig, nb::device::cpu> angles) {
    const int64_t hh = n.shape(0), w = n.shape(1);
    if (n.shape(2) != 3 || hh == 0 || w == 0) throw std::invalid_argument("bc5: expected (H, W, 3) float32 vectors");
    const int64_t bh = (hh + 3) / 4, bw = (w + 3) / 4;
    if (static_cast<int64_t>(out.shape(0)) != bh * bw * 16) throw std::invalid_argument("bc5: out holds 16 bytes a block");
    const bool measure = angles.shape(0) > 0;
    if (measure && (static_cast<int64_t>(angles.shape(0)) != hh || static_cast<int64_t>(angles.shape(1)) != w))
        throw std::invalid_argument("bc5: angles must be (H, W) or (0, 0)");
    if (quality < 0 || quality > 2) throw std::invalid_argument("bc5: quality is 0, 1 or 2");
    const float *np_ = n.data();
    uint8_t *op = out.data();
    float *ap = angles.data();
    nb::gil_scoped_release nogil;
    parallel_blocks(bh, [&](int64_t by) {
        int64_t pal[8], px[8], py[8], idx[16], ix[16], iy[16];
        double vx[16], vy[16], ox[16], oy[16];
        for (int64_t bx = 0; bx < bw; ++bx) {
            for (int k = 0; k < 16; ++k) {
                vx[k] = bc5::target(np_, hh, w, 4 * by + k / 4, 4 * bx + k % 4, 0, false);
                vy[k] = bc5::target(np_, hh, w, 4 * by + k / 4, 4 * bx + k % 4, 1, flip);
                ox[k] = 0.0;
                oy[k] = 0.0;
            }
            bc5::Best x = bc5::channel(vx, ox, 2.0, quality, pal, idx, ix);
            bc5::Best y = bc5::channel(vy, oy, 2.0, quality, pal, idx, iy);
            if (quality > 0 && x.e0 - x.e1 > 7 && y.e0 - y.e1 > 7) {
                bc5::palette(y.e0, y.e1, pal);
                for (int k = 0; k < 16; ++k) {
                    double d = static_cast<double>(pal[iy[k]]) - vy[k];
                    oy[k] = d * d;
                }
                x.cost = bc5::fit(vx, oy, x.e0, x.e1, 1.5, pal, ix);
                bc5::walk(vx, oy, 1.5, x, pal, idx, ix, quality == 1 ? bc5::JOINT_WALK : 8);
                bc5::palette(x.e0, x.e1, pal);
                for (int k = 0; k < 16; ++k) {
                    double d = static_cast<double>(pal[ix[k]]) - vx[k];
                    ox[k] = d * d;
                }
                y.cost = bc5::fit(vy, ox, y.e0, y.e1, 1.5, pal, iy);
                bc5::walk(vy, ox, 1.5, y, pal, idx, iy, quality == 1 ? bc5::JOINT_WALK : 8);
            }
            uint8_t *o = op + (by * bw + bx) * 16;
            bc5::store(o, x.e0, x.e1, ix);
            bc5::store(o + 8, y.e0, y.e1, iy);
            if (measure) {
                bc5::palette(x.e0, x.e1, px);
                bc5::palette(y.e0, y.e1, py);
                for (int k = 0; k < 16; ++k) {
                    int64_t yy = 4 * by + k / 4, xx = 4 * bx + k % 4;
                    if (yy < hh && xx < w) {
                        int64_t gy = py[iy[k]];
                        ap[yy * w + xx] = bc5::angle(np_ + (yy * w + xx) * 3, px[ix[k]], flip ? 255 - gy : gy);
                    }
                }
            }
        }
    });
}

// ------------------------------------------------------------------ radix select (normalkit.maps._select's twin)
void bits_histogram(nb::ndarray<const uint32_t, nb::ndim<1>, nb::c_contig, nb::device::cpu> bits, int64_t high,
                    nb::ndarray<int64_t, nb::ndim<1>, nb::c_contig, nb::device::cpu> counts) {
    if (counts.shape(0) < 65536) throw std::invalid_argument("counts: expected 65536 bins");
    const uint32_t *b = bits.data();
    int64_t *c = counts.data();
    const size_t n = bits.shape(0);
    nb::gil_scoped_release nogil;
    for (size_t i = 0; i < n; ++i) {
        uint32_t u = b[i];
        uint32_t key = (u >> 31) ? ~u : (u | 0x80000000u);
        int64_t top = key >> 16;
        if (high < 0)
            c[top] += 1;
        else if (top == high)
            c[key & 0xFFFFu] += 1;
    }
}

// ------------------------------------------------------------------ the frame as written (normalkit.render.draw)
// premultiplied RGBA -> straight alpha (no background) or composited over a colour: the twin is
// tests/twins/draw.py (the NumPy expression this replaces), float32 arithmetic in its order.
template <class T>
void over_typed(const T *src, int64_t pixels, const float *bg, T *dst) {
    const bool integer = std::is_same_v<T, uint8_t>;
    const float top = integer ? 255.0f : 1.0f;
    auto finish = [&](float v) -> T {
        if constexpr (std::is_same_v<T, uint8_t>) {
            float r = std::floor(v + 0.5f);
            return static_cast<T>(std::min(255.0f, std::max(0.0f, r)));
        } else {
            return v;
        }
    };
    parallel_blocks((pixels + 65535) / 65536, [&](int64_t b) {
        const int64_t end = std::min(pixels, (b + 1) * 65536);
        for (int64_t i = b * 65536; i < end; ++i) {
            const T *p = src + i * 4;
            T *q = dst + i * 4;
            const float alpha = static_cast<float>(p[3]);
            if (bg == nullptr) {
                if constexpr (std::is_same_v<T, uint8_t>) {  // exact shortcuts: v * 255 / 255 is v, and 0 is 0
                    if (p[3] == 255 || p[3] == 0) {
                        const bool on = p[3] == 255;
                        q[0] = on ? p[0] : 0;
                        q[1] = on ? p[1] : 0;
                        q[2] = on ? p[2] : 0;
                        q[3] = p[3];
                        continue;
                    }
                }
                for (int c = 0; c < 3; ++c) {
                    float v = static_cast<float>(p[c]);
                    q[c] = finish(alpha > 0 ? v * top / std::max(alpha, 1e-30f) : 0.0f);
                }
                q[3] = finish(alpha);
            } else {
                const float keep = 1.0f - alpha / top;
                for (int c = 0; c < 3; ++c) q[c] = finish(static_cast<float>(p[c]) + bg[c] * top * keep);
                q[3] = finish(top);
            }
        }
    });
}

void over_background(nb::ndarray<nb::ndim<3>, nb::c_contig, nb::device::cpu> frame,
                     nb::ndarray<const float, nb::ndim<1>, nb::c_contig, nb::device::cpu> background,
                     nb::ndarray<nb::ndim<3>, nb::c_contig, nb::device::cpu> out) {
    if (frame.shape(2) != 4 || out.shape(0) != frame.shape(0) || out.shape(1) != frame.shape(1) || out.shape(2) != 4 ||
        out.dtype() != frame.dtype())
        throw std::invalid_argument("frame: expected (H, W, 4) and an out of its shape and type");
    if (background.shape(0) != 0 && background.shape(0) != 3)
        throw std::invalid_argument("background: expected 3 values, or none");
    const int64_t pixels = static_cast<int64_t>(frame.shape(0) * frame.shape(1));
    const float *bg = background.shape(0) ? background.data() : nullptr;
    nb::gil_scoped_release nogil;
    if (frame.dtype() == nb::dtype<uint8_t>())
        over_typed(static_cast<const uint8_t *>(frame.data()), pixels, bg, static_cast<uint8_t *>(out.data()));
    else if (frame.dtype() == nb::dtype<float>())
        over_typed(static_cast<const float *>(frame.data()), pixels, bg, static_cast<float *>(out.data()));
    else
        throw std::invalid_argument("frame: expected uint8 or float32");
}

// ------------------------------------------------------------------ tangents: welding and Lengyel's method
// (normalkit.tangents.weld and .lengyel; their twins are tests/twins/weld.py and tests/twins/lengyel.py)
int64_t weld(nb::ndarray<const float, nb::ndim<2>, nb::c_contig, nb::device::cpu> rows,
             nb::ndarray<int64_t, nb::ndim<1>, nb::c_contig, nb::device::cpu> ids,
             nb::ndarray<int64_t, nb::ndim<1>, nb::c_contig, nb::device::cpu> first) {
    const int64_t n = rows.shape(0), k = rows.shape(1);
    if (static_cast<int64_t>(ids.shape(0)) != n || static_cast<int64_t>(first.shape(0)) != n)
        throw std::invalid_argument("weld: ids and first need one entry per row");
    const float *r = rows.data();
    int64_t *id = ids.data(), *fi = first.data();
    nb::gil_scoped_release nogil;
    int64_t size = 1;
    while (size < 2 * n + 2) size *= 2;
    std::vector<int64_t> table(size, -1);
    const uint64_t mask = static_cast<uint64_t>(size - 1);
    int64_t count = 0;
    for (int64_t i = 0; i < n; ++i) {  // rows with -0.0 made +0.0 by the caller: equal floats, equal bits
        uint64_t h = 1469598103934665603ull;
        for (int64_t j = 0; j < k; ++j) {
            uint32_t bits;
            std::memcpy(&bits, r + i * k + j, 4);
            h = (h ^ bits) * 1099511628211ull;
        }
        h ^= h >> 29;
        uint64_t slot = h & mask;
        for (;;) {
            int64_t e = table[slot];
            if (e < 0) {
                table[slot] = i;
                id[i] = count;
                fi[count] = i;
                ++count;
                break;
            }
            bool same = true;
            for (int64_t j = 0; j < k; ++j)
                if (r[e * k + j] != r[i * k + j]) {
                    same = false;
                    break;
                }
            if (same) {
                id[i] = id[e];
                break;
            }
            slot = (slot + 1) & mask;
        }
    }
    return count;
}

void lengyel(nb::ndarray<const float, nb::ndim<2>, nb::c_contig, nb::device::cpu> p,
             nb::ndarray<const float, nb::ndim<2>, nb::c_contig, nb::device::cpu> nrm,
             nb::ndarray<const float, nb::ndim<2>, nb::c_contig, nb::device::cpu> uv,
             nb::ndarray<const int64_t, nb::ndim<2>, nb::c_contig, nb::device::cpu> faces,
             nb::ndarray<float, nb::ndim<2>, nb::c_contig, nb::device::cpu> out) {
    const int64_t nv = p.shape(0), nf = faces.shape(0);
    if (p.shape(1) != 3 || nrm.shape(0) != p.shape(0) || nrm.shape(1) != 3 || uv.shape(0) != p.shape(0) ||
        uv.shape(1) < 2 || faces.shape(1) != 3 || out.shape(0) != p.shape(0) || out.shape(1) != 4)
        throw std::invalid_argument("lengyel: positions, normals, uvs (n, 3/3/2), faces (m, 3), out (n, 4)");
    const float *P = p.data(), *N = nrm.data(), *U = uv.data();
    const int64_t *F = faces.data();
    const int64_t us = uv.shape(1);
    for (int64_t i = 0; i < nf * 3; ++i)
        if (F[i] < 0 || F[i] >= nv) throw std::invalid_argument("faces: an index outside the vertices");
    float *O = out.data();
    nb::gil_scoped_release nogil;
    std::vector<double> tacc(nv * 3, 0.0), bacc(nv * 3, 0.0);
    for (int64_t f = 0; f < nf; ++f) {
        const int64_t i0 = F[f * 3], i1 = F[f * 3 + 1], i2 = F[f * 3 + 2];
        double x1 = static_cast<double>(U[i1 * us]) - U[i0 * us];
        double x2 = static_cast<double>(U[i2 * us]) - U[i0 * us];
        double y1 = -(static_cast<double>(U[i1 * us + 1]) - U[i0 * us + 1]);
        double y2 = -(static_cast<double>(U[i2 * us + 1]) - U[i0 * us + 1]);
        double det = x1 * y2 - x2 * y1;
        if (std::abs(det) < 1e-20) continue;
        double r = 1.0 / det;
        for (int k = 0; k < 3; ++k) {
            double e1 = static_cast<double>(P[i1 * 3 + k]) - P[i0 * 3 + k];
            double e2 = static_cast<double>(P[i2 * 3 + k]) - P[i0 * 3 + k];
            double t = (e1 * y2 - e2 * y1) * r;
            double b = (e2 * x1 - e1 * x2) * r;
            tacc[i0 * 3 + k] += t;
            tacc[i1 * 3 + k] += t;
            tacc[i2 * 3 + k] += t;
            bacc[i0 * 3 + k] += b;
            bacc[i1 * 3 + k] += b;
            bacc[i2 * 3 + k] += b;
        }
    }
    for (int64_t v = 0; v < nv; ++v) {
        double nx = N[v * 3], ny = N[v * 3 + 1], nz = N[v * 3 + 2];
        double tx = tacc[v * 3], ty = tacc[v * 3 + 1], tz = tacc[v * 3 + 2];
        double d = tx * nx + ty * ny + tz * nz;
        double ox = tx - d * nx, oy = ty - d * ny, oz = tz - d * nz;
        double length = std::sqrt(ox * ox + oy * oy + oz * oz);
        if (length < 1e-20) {
            double ax = std::abs(nx) < 0.9 ? 1.0 : 0.0, ay = std::abs(nx) < 0.9 ? 0.0 : 1.0, az = 0.0;
            d = ax * nx + ay * ny + az * nz;
            ox = ax - d * nx;
            oy = ay - d * ny;
            oz = az - d * nz;
            length = std::sqrt(ox * ox + oy * oy + oz * oz);
        }
        O[v * 4] = static_cast<float>(ox / length);
        O[v * 4 + 1] = static_cast<float>(oy / length);
        O[v * 4 + 2] = static_cast<float>(oz / length);
        double bx = bacc[v * 3], by = bacc[v * 3 + 1], bz = bacc[v * 3 + 2];
        double cx = ty * bz - tz * by, cy = tz * bx - tx * bz, cz = tx * by - ty * bx;
        O[v * 4 + 3] = cx * nx + cy * ny + cz * nz < 0 ? -1.0f : 1.0f;
    }
}

// ------------------------------------------------------------------ generate's ambient occlusion (generate/surface.py)
inline int64_t pymod(int64_t a, int64_t m) { return ((a % m) + m) % m; }

inline double sample(const double *h, int64_t hh, int64_t w, double x, double y, bool wrap) {
    double fx0 = std::floor(x), fy0 = std::floor(y);
    int64_t x0 = static_cast<int64_t>(fx0), y0 = static_cast<int64_t>(fy0);
    double fx = x - fx0, fy = y - fy0;
    int64_t xa, xb, ya, yb;
    if (wrap) {
        xa = pymod(x0, w);
        xb = pymod(x0 + 1, w);
        ya = pymod(y0, hh);
        yb = pymod(y0 + 1, hh);
    } else {
        xa = std::min(std::max<int64_t>(x0, 0), w - 1);
        xb = std::min(std::max<int64_t>(x0 + 1, 0), w - 1);
        ya = std::min(std::max<int64_t>(y0, 0), hh - 1);
        yb = std::min(std::max<int64_t>(y0 + 1, 0), hh - 1);
    }
    double top = h[ya * w + xa] * (1.0 - fx) + h[ya * w + xb] * fx;
    double bottom = h[yb * w + xa] * (1.0 - fx) + h[yb * w + xb] * fx;
    return top * (1.0 - fy) + bottom * fy;
}

void ambient_occlusion(nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu> height,
                       nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu> cos_d,
                       nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu> sin_d, int64_t radius,
                       bool wrap, nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu> out) {
    const int64_t hh = height.shape(0), w = height.shape(1), n = cos_d.shape(0);
    if (sin_d.shape(0) != cos_d.shape(0) || out.shape(0) != height.shape(0) || out.shape(1) != height.shape(1) ||
        n < 1 || radius < 1 || hh < 1 || w < 1)
        throw std::invalid_argument("ambient_occlusion: height (H, W), directions (n,) twice, radius >= 1, out (H, W)");
    const double *h = height.data(), *c = cos_d.data(), *s = sin_d.data();
    double *o = out.data();
    nb::gil_scoped_release nogil;
    parallel_blocks(hh, [&](int64_t y) {
        for (int64_t x = 0; x < w; ++x) {
            const double here = h[y * w + x];
            double total = 0.0;
            for (int64_t k = 0; k < n; ++k) {
                double m = 0.0;
                for (int64_t st = 1; st <= radius; ++st) {
                    double rise = (sample(h, hh, w, x + st * c[k], y + st * s[k], wrap) - here) / st;
                    if (rise > m) m = rise;
                }
                total += 1.0 / (1.0 + m * m);
            }
            o[y * w + x] = total / n;
        }
    });
}

// ------------------------------------------------------------------ the baker (normalkit.bake; twins: tests/twins/bake_*.py)
// Single-threaded calls that hold no GIL: the bake runs two chunks on two Python threads (bake/core.py).
template <class T, int D>
using Arr = nb::ndarray<T, nb::ndim<D>, nb::c_contig, nb::device::cpu>;

void check_rows(size_t a, size_t b, const char *what) {
    if (a != b) throw std::invalid_argument(std::string(what) + ": arrays of different lengths");
}

void check_index(const int32_t *faces, size_t m, size_t nv, const char *what) {
    for (size_t i = 0; i < m * 3; ++i)
        if (faces[i] < 0 || static_cast<size_t>(faces[i]) >= nv)
            throw std::invalid_argument(std::string(what) + ": a face index outside the vertices");
}

void check_tri(const int64_t *tri, size_t n, size_t nf, bool allow_miss, const char *what) {
    for (size_t i = 0; i < n; ++i)
        if ((tri[i] < 0 && !allow_miss) || tri[i] >= static_cast<int64_t>(nf))
            throw std::invalid_argument(std::string(what) + ": a triangle index outside the mesh");
}

void bake_surface(Arr<const float, 2> pos, Arr<const float, 2> nrm, Arr<const float, 2> tan, Arr<const int32_t, 2> faces,
                  Arr<const float, 2> cage, Arr<const int64_t, 1> tri, Arr<const double, 2> bary, double extrusion,
                  double max_distance, Arr<double, 2> p, Arr<double, 2> vn, Arr<double, 2> vt, Arr<double, 1> w,
                  Arr<float, 2> origin, Arr<float, 2> direction, Arr<float, 1> length) {
    const size_t n = tri.shape(0), nv = pos.shape(0);
    if (pos.shape(1) != 3 || nrm.shape(0) != nv || nrm.shape(1) != 3 || tan.shape(0) != nv || tan.shape(1) != 4 ||
        faces.shape(1) != 3 || (cage.shape(0) != 0 && (cage.shape(0) != nv || cage.shape(1) != 3)) ||
        bary.shape(0) != n || bary.shape(1) != 3)
        throw std::invalid_argument("surface: positions, normals (n, 3), tangents (n, 4), faces (m, 3), cage, bary");
    for (auto sz : {p.shape(0), vn.shape(0), vt.shape(0), w.shape(0), origin.shape(0), direction.shape(0), length.shape(0)})
        check_rows(sz, n, "surface");
    check_index(faces.data(), faces.shape(0), nv, "faces");
    check_tri(tri.data(), n, faces.shape(0), false, "tri");
    const float *P = pos.data(), *N = nrm.data(), *T = tan.data(), *C = cage.data();
    const int32_t *F = faces.data();
    const int64_t *tr = tri.data();
    const double *B = bary.data();
    double *po = p.data(), *vno = vn.data(), *vto = vt.data(), *wo = w.data();
    float *oo = origin.data(), *dr = direction.data(), *lo = length.data();
    const bool use_cage = cage.shape(0) > 0;
    nb::gil_scoped_release nogil;
    for (size_t q = 0; q < n; ++q) {
        const int64_t f = tr[q];
        double ww = 0.0, cx = 0.0, cy = 0.0, cz = 0.0;
        for (int k = 0; k < 3; ++k) po[q * 3 + k] = vno[q * 3 + k] = vto[q * 3 + k] = 0.0;
        for (int c = 0; c < 3; ++c) {
            const int64_t v = F[f * 3 + c];
            const double b = B[q * 3 + c];
            for (int k = 0; k < 3; ++k) {
                po[q * 3 + k] += b * P[v * 3 + k];
                vno[q * 3 + k] += b * N[v * 3 + k];
                vto[q * 3 + k] += b * T[v * 4 + k];
            }
            ww += b * T[v * 4 + 3];
            if (use_cage) {
                cx += b * C[v * 3];
                cy += b * C[v * 3 + 1];
                cz += b * C[v * 3 + 2];
            }
        }
        wo[q] = ww;
        if (use_cage) {
            double dx = po[q * 3] - cx, dy = po[q * 3 + 1] - cy, dz = po[q * 3 + 2] - cz;
            double d = std::sqrt(dx * dx + dy * dy + dz * dz);
            double inv = 1.0 / std::max(d, 1e-30);
            oo[q * 3] = static_cast<float>(cx);
            oo[q * 3 + 1] = static_cast<float>(cy);
            oo[q * 3 + 2] = static_cast<float>(cz);
            dr[q * 3] = static_cast<float>(dx * inv);
            dr[q * 3 + 1] = static_cast<float>(dy * inv);
            dr[q * 3 + 2] = static_cast<float>(dz * inv);
            lo[q] = static_cast<float>(d + max_distance);
        } else {
            const double *vq = vno + q * 3;
            double ln = std::sqrt(vq[0] * vq[0] + vq[1] * vq[1] + vq[2] * vq[2]);
            double inv = 1.0 / std::max(ln, 1e-30);
            for (int k = 0; k < 3; ++k) {
                oo[q * 3 + k] = static_cast<float>(po[q * 3 + k] + extrusion * vq[k] * inv);
                dr[q * 3 + k] = static_cast<float>(-vq[k] * inv);
            }
            lo[q] = static_cast<float>(extrusion + max_distance);
        }
    }
}

void bake_normal_at(Arr<const float, 2> normals, Arr<const int32_t, 2> faces, Arr<const int64_t, 1> tri,
                    Arr<const double, 1> u, Arr<const double, 1> v, Arr<double, 2> out) {
    const size_t n = tri.shape(0);
    check_rows(u.shape(0), n, "normal_at");
    check_rows(v.shape(0), n, "normal_at");
    check_rows(out.shape(0), n, "normal_at");
    if (normals.shape(1) != 3 || faces.shape(1) != 3 || out.shape(1) != 3)
        throw std::invalid_argument("normal_at: normals (n, 3), faces (m, 3), out (k, 3)");
    check_index(faces.data(), faces.shape(0), normals.shape(0), "faces");
    check_tri(tri.data(), n, faces.shape(0), true, "tri");
    const float *Nn = normals.data();
    const int32_t *F = faces.data();
    const int64_t *tr = tri.data();
    const double *U = u.data(), *V = v.data();
    double *o = out.data();
    nb::gil_scoped_release nogil;
    for (size_t q = 0; q < n; ++q) {
        const int64_t f = tr[q];
        if (f < 0) continue;
        const int64_t a = F[f * 3], b = F[f * 3 + 1], c = F[f * 3 + 2];
        const double b0 = 1.0 - U[q] - V[q];
        double x = b0 * Nn[a * 3] + U[q] * Nn[b * 3] + V[q] * Nn[c * 3];
        double y = b0 * Nn[a * 3 + 1] + U[q] * Nn[b * 3 + 1] + V[q] * Nn[c * 3 + 1];
        double z = b0 * Nn[a * 3 + 2] + U[q] * Nn[b * 3 + 2] + V[q] * Nn[c * 3 + 2];
        double inv = 1.0 / std::sqrt(x * x + y * y + z * z);
        o[q * 3] = x * inv;
        o[q * 3 + 1] = y * inv;
        o[q * 3 + 2] = z * inv;
    }
}

void bake_to_tangent(Arr<const double, 2> vn, Arr<const double, 2> vt, Arr<const double, 1> w, Arr<const double, 2> nh,
                     bool orthonormal, Arr<double, 2> out) {
    const size_t n = vn.shape(0);
    for (auto sz : {vt.shape(0), w.shape(0), nh.shape(0), out.shape(0)}) check_rows(sz, n, "to_tangent");
    const double *VN = vn.data(), *VT = vt.data(), *W = w.data(), *NH = nh.data();
    double *o = out.data();
    nb::gil_scoped_release nogil;
    for (size_t q = 0; q < n; ++q) {
        double nx = VN[q * 3], ny = VN[q * 3 + 1], nz = VN[q * 3 + 2];
        double tx = VT[q * 3], ty = VT[q * 3 + 1], tz = VT[q * 3 + 2];
        if (orthonormal) {
            double inv = 1.0 / std::sqrt(nx * nx + ny * ny + nz * nz);
            nx *= inv;
            ny *= inv;
            nz *= inv;
            double d = tx * nx + ty * ny + tz * nz;
            tx = tx - d * nx;
            ty = ty - d * ny;
            tz = tz - d * nz;
            inv = 1.0 / std::sqrt(tx * tx + ty * ty + tz * tz);
            tx *= inv;
            ty *= inv;
            tz *= inv;
        }
        const double s = W[q];
        double bx = s * (ny * tz - nz * ty), by = s * (nz * tx - nx * tz), bz = s * (nx * ty - ny * tx);
        double bnx = by * nz - bz * ny, bny = bz * nx - bx * nz, bnz = bx * ny - by * nx;
        double ntx = ny * tz - nz * ty, nty = nz * tx - nx * tz, ntz = nx * ty - ny * tx;
        double tbx = ty * bz - tz * by, tby = tz * bx - tx * bz, tbz = tx * by - ty * bx;
        double det = tx * bnx + ty * bny + tz * bnz;
        double hx = NH[q * 3], hy = NH[q * 3 + 1], hz = NH[q * 3 + 2];
        double m0 = (bnx * hx + bny * hy + bnz * hz) / det;
        double m1 = (ntx * hx + nty * hy + ntz * hz) / det;
        double m2 = (tbx * hx + tby * hy + tbz * hz) / det;
        double inv = 1.0 / std::sqrt(m0 * m0 + m1 * m1 + m2 * m2);
        o[q * 3] = m0 * inv;
        o[q * 3 + 1] = m1 * inv;
        o[q * 3 + 2] = m2 * inv;
    }
}

void bake_normalize(Arr<const double, 2> acc, Arr<const bool, 1> covered, Arr<float, 2> out) {
    const size_t n = acc.shape(0);
    check_rows(covered.shape(0), n, "normalize");
    check_rows(out.shape(0), n, "normalize");
    const double *A = acc.data();
    const bool *cv = covered.data();
    float *o = out.data();
    nb::gil_scoped_release nogil;
    for (size_t q = 0; q < n; ++q) {
        if (!cv[q]) continue;
        double x = A[q * 3], y = A[q * 3 + 1], z = A[q * 3 + 2];
        double ln = std::sqrt(x * x + y * y + z * z);
        if (ln > 0) {
            o[q * 3] = static_cast<float>(x / ln);
            o[q * 3 + 1] = static_cast<float>(y / ln);
            o[q * 3 + 2] = static_cast<float>(z / ln);
        }
    }
}

void bake_hit_values(Arr<const float, 2> pos, Arr<const int32_t, 2> faces, Arr<const double, 1> curvature,
                     Arr<const int64_t, 1> tri, Arr<const double, 2> bary, Arr<const double, 2> p,
                     Arr<const float, 2> direction, Arr<double, 1> height, Arr<double, 1> curv) {
    const size_t n = tri.shape(0);
    const bool want_h = height.shape(0) > 0, want_c = curv.shape(0) > 0;
    check_rows(bary.shape(0), n, "hit_values");
    check_rows(p.shape(0), n, "hit_values");
    check_rows(direction.shape(0), n, "hit_values");
    if (want_h) check_rows(height.shape(0), n, "hit_values");
    if (want_c) {
        check_rows(curv.shape(0), n, "hit_values");
        check_rows(curvature.shape(0), pos.shape(0), "curvature");
    }
    check_index(faces.data(), faces.shape(0), pos.shape(0), "faces");
    check_tri(tri.data(), n, faces.shape(0), false, "tri");
    const float *P = pos.data(), *D = direction.data();
    const int32_t *F = faces.data();
    const int64_t *tr = tri.data();
    const double *K = curvature.data(), *B = bary.data(), *S = p.data();
    double *H = height.data(), *Cv = curv.data();
    nb::gil_scoped_release nogil;
    for (size_t q = 0; q < n; ++q) {
        const int64_t f = tr[q];
        const double *b = B + q * 3;
        if (want_h) {
            double acc = 0.0;
            for (int k = 0; k < 3; ++k) {
                double x = b[0] * P[F[f * 3] * 3 + k] + b[1] * P[F[f * 3 + 1] * 3 + k] + b[2] * P[F[f * 3 + 2] * 3 + k];
                acc += (x - S[q * 3 + k]) * -static_cast<double>(D[q * 3 + k]);
            }
            H[q] = acc;
        }
        if (want_c) Cv[q] = b[0] * K[F[f * 3]] + b[1] * K[F[f * 3 + 1]] + b[2] * K[F[f * 3 + 2]];
    }
}

void bake_scatter_add(Arr<double, 2> acc, Arr<const int64_t, 1> idx, Arr<const double, 2> values) {
    const size_t n = idx.shape(0), c = values.shape(1);
    check_rows(values.shape(0), n, "scatter_add");
    if (acc.shape(1) != c) throw std::invalid_argument("scatter_add: channels differ");
    const int64_t *I = idx.data();
    for (size_t q = 0; q < n; ++q)
        if (I[q] < 0 || static_cast<size_t>(I[q]) >= acc.shape(0))
            throw std::invalid_argument("scatter_add: an index outside the accumulator");
    double *A = acc.data();
    const double *V = values.data();
    nb::gil_scoped_release nogil;
    for (size_t q = 0; q < n; ++q)
        for (size_t k = 0; k < c; ++k) A[I[q] * c + k] += V[q * c + k];
}

void bake_mean(Arr<const double, 2> acc, Arr<const int32_t, 1> count, Arr<const bool, 1> covered, Arr<float, 2> out) {
    const size_t n = acc.shape(0), c = acc.shape(1);
    check_rows(count.shape(0), n, "mean");
    check_rows(covered.shape(0), n, "mean");
    check_rows(out.shape(0), n, "mean");
    if (out.shape(1) != c) throw std::invalid_argument("mean: channels differ");
    const double *A = acc.data();
    const int32_t *Cn = count.data();
    const bool *cv = covered.data();
    float *o = out.data();
    nb::gil_scoped_release nogil;
    for (size_t q = 0; q < n; ++q)
        if (cv[q])
            for (size_t k = 0; k < c; ++k) o[q * c + k] = static_cast<float>(A[q * c + k] / Cn[q]);
}

// UV rasterisation (normalkit.bake.raster; twin: tests/twins/bake_raster.py)
constexpr int MAX_TILES = 16;

inline double seg_dist2(double px, double py, double ax, double ay, double bx, double by) {
    double dx = bx - ax, dy = by - ay;
    double den = dx * dx + dy * dy;
    double t = den == 0 ? 0.0 : std::min(1.0, std::max(0.0, ((px - ax) * dx + (py - ay) * dy) / den));
    double ex = ax + t * dx - px, ey = ay + t * dy - py;
    return ex * ex + ey * ey;
}

struct Raster {
    const double *uv;
    int64_t width, height;
    double ox, oy, dilate;
    int32_t *tri;
    double *bary, *dist2;
    int32_t *count;

    void triangle(int64_t f, int64_t a, int64_t b, int64_t c, int64_t tu, int64_t tv) {
        double ax = (uv[a * 2] - tu) * width - 0.5 - ox, ay = (uv[a * 2 + 1] - tv) * height - 0.5 - oy;
        double bx = (uv[b * 2] - tu) * width - 0.5 - ox, by = (uv[b * 2 + 1] - tv) * height - 0.5 - oy;
        double cx = (uv[c * 2] - tu) * width - 0.5 - ox, cy = (uv[c * 2 + 1] - tv) * height - 0.5 - oy;
        double area = (bx - ax) * (cy - ay) - (cx - ax) * (by - ay);
        if (std::abs(area) < 1e-12) return;
        int64_t j0 = std::max<int64_t>(static_cast<int64_t>(std::floor(std::min({ax, bx, cx}) - dilate)), 0);
        int64_t j1 = std::min<int64_t>(static_cast<int64_t>(std::ceil(std::max({ax, bx, cx}) + dilate)), width - 1);
        int64_t i0 = std::max<int64_t>(static_cast<int64_t>(std::floor(std::min({ay, by, cy}) - dilate)), 0);
        int64_t i1 = std::min<int64_t>(static_cast<int64_t>(std::ceil(std::max({ay, by, cy}) + dilate)), height - 1);
        double inv = 1.0 / area;
        for (int64_t i = i0; i <= i1; ++i)
            for (int64_t j = j0; j <= j1; ++j) {
                const double px = static_cast<double>(j), py = static_cast<double>(i);
                const double w0 = ((bx - px) * (cy - py) - (cx - px) * (by - py)) * inv;
                const double w1 = ((cx - px) * (ay - py) - (ax - px) * (cy - py)) * inv;
                const double w2 = 1.0 - w0 - w1;
                const int64_t k = i * width + j;
                if (w0 >= -1e-9 && w1 >= -1e-9 && w2 >= -1e-9) {
                    if (dist2[k] == 0.0 && tri[k] >= 0 && std::min({w0, w1, w2}) > 1e-7) count[k] += 1;
                    if (dist2[k] > 0.0 || tri[k] < 0) {
                        tri[k] = static_cast<int32_t>(f);
                        bary[k * 3] = w0;
                        bary[k * 3 + 1] = w1;
                        bary[k * 3 + 2] = w2;
                        dist2[k] = 0.0;
                        count[k] += 1;
                    }
                    continue;
                }
                if (dilate <= 0 || dist2[k] == 0.0) continue;
                double d2 = std::min({seg_dist2(px, py, ax, ay, bx, by), seg_dist2(px, py, bx, by, cx, cy),
                                      seg_dist2(px, py, cx, cy, ax, ay)});
                if (d2 <= dilate * dilate && d2 < dist2[k]) {
                    tri[k] = static_cast<int32_t>(f);
                    bary[k * 3] = w0;
                    bary[k * 3 + 1] = w1;
                    bary[k * 3 + 2] = w2;
                    dist2[k] = d2;
                }
            }
    }
};

void rasterize(Arr<const double, 2> uv, Arr<const int64_t, 2> faces, int64_t width, int64_t height, double offset_x,
               double offset_y, double dilate, Arr<int32_t, 2> tri, Arr<double, 3> bary, Arr<double, 2> dist2,
               Arr<int32_t, 2> count) {
    const size_t nf = faces.shape(0), nv = uv.shape(0);
    if (uv.shape(1) != 2 || faces.shape(1) != 3 || width < 1 || height < 1)
        throw std::invalid_argument("rasterize: uv (n, 2), faces (m, 3), a positive size");
    for (auto *a : {&tri, &count})
        if (a->shape(0) != static_cast<size_t>(height) || a->shape(1) != static_cast<size_t>(width))
            throw std::invalid_argument("rasterize: outputs of the raster's size");
    if (bary.shape(0) != static_cast<size_t>(height) || bary.shape(1) != static_cast<size_t>(width) ||
        bary.shape(2) != 3 || dist2.shape(0) != static_cast<size_t>(height) ||
        dist2.shape(1) != static_cast<size_t>(width))
        throw std::invalid_argument("rasterize: outputs of the raster's size");
    const int64_t *F = faces.data();
    for (size_t i = 0; i < nf * 3; ++i)
        if (F[i] < 0 || static_cast<size_t>(F[i]) >= nv) throw std::invalid_argument("faces: an index outside the UVs");
    Raster r{uv.data(), width, height, offset_x, offset_y, dilate, tri.data(), bary.data(), dist2.data(), count.data()};
    const double *U = uv.data();
    nb::gil_scoped_release nogil;
    for (size_t f = 0; f < nf; ++f) {
        const int64_t a = F[f * 3], b = F[f * 3 + 1], c = F[f * 3 + 2];
        const double pad_u = (dilate + 1.0) / width, pad_v = (dilate + 1.0) / height;
        int64_t tu0 = static_cast<int64_t>(std::floor(std::min({U[a * 2], U[b * 2], U[c * 2]}) - pad_u));
        int64_t tu1 = static_cast<int64_t>(std::floor(std::max({U[a * 2], U[b * 2], U[c * 2]}) + pad_u));
        int64_t tv0 = static_cast<int64_t>(std::floor(std::min({U[a * 2 + 1], U[b * 2 + 1], U[c * 2 + 1]}) - pad_v));
        int64_t tv1 = static_cast<int64_t>(std::floor(std::max({U[a * 2 + 1], U[b * 2 + 1], U[c * 2 + 1]}) + pad_v));
        if ((tu1 - tu0 + 1) * (tv1 - tv0 + 1) > MAX_TILES) {
            tu0 = tu1 = static_cast<int64_t>(std::floor((U[a * 2] + U[b * 2] + U[c * 2]) / 3));
            tv0 = tv1 = static_cast<int64_t>(std::floor((U[a * 2 + 1] + U[b * 2 + 1] + U[c * 2 + 1]) / 3));
        }
        for (int64_t tu = tu0; tu <= tu1; ++tu)
            for (int64_t tv = tv0; tv <= tv1; ++tv) r.triangle(static_cast<int64_t>(f), a, b, c, tu, tv);
    }
}

// the closest point of a few candidate triangles (normalkit.bake.rays; Ericson 5.1.5; twin: tests/twins/bake_rays.py)
inline void closest_bary(const double *p, const double *a, const double *b, const double *c, double *w) {
    double ab[3], ac[3], ap[3], bp[3], cp[3];
    for (int k = 0; k < 3; ++k) {
        ab[k] = b[k] - a[k];
        ac[k] = c[k] - a[k];
        ap[k] = p[k] - a[k];
    }
    auto dot = [](const double *x, const double *y) { return x[0] * y[0] + x[1] * y[1] + x[2] * y[2]; };
    double d1 = dot(ab, ap), d2 = dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) {
        w[0] = 1.0; w[1] = 0.0; w[2] = 0.0;
        return;
    }
    for (int k = 0; k < 3; ++k) bp[k] = p[k] - b[k];
    double d3 = dot(ab, bp), d4 = dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) {
        w[0] = 0.0; w[1] = 1.0; w[2] = 0.0;
        return;
    }
    double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        double v = d1 / (d1 - d3);
        w[0] = 1 - v; w[1] = v; w[2] = 0.0;
        return;
    }
    for (int k = 0; k < 3; ++k) cp[k] = p[k] - c[k];
    double d5 = dot(ab, cp), d6 = dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) {
        w[0] = 0.0; w[1] = 0.0; w[2] = 1.0;
        return;
    }
    double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) {
        double ww = d2 / (d2 - d6);
        w[0] = 1 - ww; w[1] = 0.0; w[2] = ww;
        return;
    }
    double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        double ww = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        w[0] = 0.0; w[1] = 1 - ww; w[2] = ww;
        return;
    }
    double den = 1.0 / (va + vb + vc);
    double v = vb * den, ww = vc * den;
    w[0] = 1 - v - ww; w[1] = v; w[2] = ww;
}

void closest(Arr<const double, 2> points, Arr<const double, 2> pos, Arr<const int64_t, 2> faces,
             Arr<const int64_t, 2> cand, Arr<int64_t, 1> tri_out, Arr<double, 2> bary_out) {
    const size_t n = points.shape(0), kc = cand.shape(1);
    check_rows(cand.shape(0), n, "closest");
    check_rows(tri_out.shape(0), n, "closest");
    check_rows(bary_out.shape(0), n, "closest");
    const int64_t *F = faces.data(), *Cd = cand.data();
    for (size_t i = 0; i < faces.shape(0) * 3; ++i)
        if (F[i] < 0 || static_cast<size_t>(F[i]) >= pos.shape(0)) throw std::invalid_argument("faces: an index outside");
    for (size_t i = 0; i < n * kc; ++i)
        if (Cd[i] < 0 || static_cast<size_t>(Cd[i]) >= faces.shape(0)) throw std::invalid_argument("cand: outside");
    const double *Pt = points.data(), *Ps = pos.data();
    int64_t *T = tri_out.data();
    double *Bo = bary_out.data();
    nb::gil_scoped_release nogil;
    for (size_t q = 0; q < n; ++q) {
        double best = INFINITY;
        const double *p = Pt + q * 3;
        for (size_t c = 0; c < kc; ++c) {
            const int64_t f = Cd[q * kc + c];
            const double *a = Ps + F[f * 3] * 3, *b = Ps + F[f * 3 + 1] * 3, *cc = Ps + F[f * 3 + 2] * 3;
            double w[3];
            closest_bary(p, a, b, cc, w);
            double d = 0.0;
            for (int k = 0; k < 3; ++k) {
                double x = w[0] * a[k] + w[1] * b[k] + w[2] * cc[k];
                d += (x - p[k]) * (x - p[k]);
            }
            if (d < best) {
                best = d;
                T[q] = f;
                Bo[q * 3] = w[0];
                Bo[q * 3 + 1] = w[1];
                Bo[q * 3 + 2] = w[2];
            }
        }
    }
}

// the bake's hemisphere rays and curvature (normalkit.bake.maps; twins: tests/twins/bake_maps.py)
// in unsigned arithmetic: the twin's int64 products wrap (numba), which signed C++ may not (UBSan found it);
// the low 32 bits kept are the same either way
inline int64_t mix32(int64_t v) {
    uint64_t x = static_cast<uint64_t>(v) & 0xFFFFFFFFull;
    x ^= x >> 16;
    x = (x * 0x7FEB352Dull) & 0xFFFFFFFFull;
    x ^= x >> 15;
    x = (x * 0x846CA68Bull) & 0xFFFFFFFFull;
    x ^= x >> 16;
    return static_cast<int64_t>(x);
}

inline double radical_inverse(int64_t i) {
    double r = 0.0, f = 0.5;
    while (i > 0) {
        if (i & 1) r += f;
        i >>= 1;
        f *= 0.5;
    }
    return r;
}

void hemisphere(Arr<const double, 2> points, Arr<const double, 2> normals, Arr<const double, 2> geo,
                Arr<const int64_t, 1> seeds, int64_t rays, double sign, double offset, Arr<float, 2> origins,
                Arr<float, 2> directions) {
    const size_t n = points.shape(0);
    for (auto sz : {normals.shape(0), geo.shape(0), seeds.shape(0)}) check_rows(sz, n, "hemisphere");
    if (rays < 1 || origins.shape(0) != n * rays || directions.shape(0) != n * rays)
        throw std::invalid_argument("hemisphere: rays >= 1 and (n * rays, 3) outputs");
    const double *Pt = points.data(), *Nm = normals.data(), *G = geo.data();
    const int64_t *Sd = seeds.data();
    float *O = origins.data(), *D = directions.data();
    nb::gil_scoped_release nogil;
    for (size_t q = 0; q < n; ++q) {
        double nx = sign * Nm[q * 3], ny = sign * Nm[q * 3 + 1], nz = sign * Nm[q * 3 + 2];
        double gx = G[q * 3], gy = G[q * 3 + 1], gz = G[q * 3 + 2];
        if (gx * nx + gy * ny + gz * nz < 0) {
            gx = -gx;
            gy = -gy;
            gz = -gz;
        }
        double s = nz >= 0 ? 1.0 : -1.0;
        double a = -1.0 / (s + nz);
        double b = nx * ny * a;
        double t1x = 1.0 + s * nx * nx * a, t1y = s * b, t1z = -s * nx;
        double t2x = b, t2y = s + ny * ny * a, t2z = -ny;
        int64_t h = mix32(Sd[q] ^ (Sd[q] >> 32));
        double r1 = (h & 0xFFFF) / 65536.0;
        double r2 = (mix32(h + 0x9E3779B9ll) & 0xFFFF) / 65536.0;
        double ox = Pt[q * 3] + offset * gx, oy = Pt[q * 3 + 1] + offset * gy, oz = Pt[q * 3 + 2] + offset * gz;
        for (int64_t r = 0; r < rays; ++r) {
            double u1 = (r + 0.5) / rays + r1;
            u1 -= std::floor(u1);
            double u2 = radical_inverse(r) + r2;
            u2 -= std::floor(u2);
            double rad = std::sqrt(u1);
            double phi = 2.0 * 3.141592653589793 * u2;
            double lx = rad * std::cos(phi), ly = rad * std::sin(phi), lz = std::sqrt(std::max(0.0, 1.0 - u1));
            const size_t k = q * rays + r;
            O[k * 3] = static_cast<float>(ox);
            O[k * 3 + 1] = static_cast<float>(oy);
            O[k * 3 + 2] = static_cast<float>(oz);
            D[k * 3] = static_cast<float>(lx * t1x + ly * t2x + lz * nx);
            D[k * 3 + 1] = static_cast<float>(lx * t1y + ly * t2y + lz * ny);
            D[k * 3 + 2] = static_cast<float>(lx * t1z + ly * t2z + lz * nz);
        }
    }
}

void occlusion(Arr<const int32_t, 1> hit, Arr<const float, 2> directions, Arr<const double, 2> normals, int64_t rays,
               Arr<double, 1> ao, Arr<double, 2> bent) {
    const size_t n = ao.shape(0);
    if (rays < 1 || hit.shape(0) != n * rays || directions.shape(0) != n * rays || normals.shape(0) != n ||
        bent.shape(0) != n)
        throw std::invalid_argument("occlusion: (n * rays) hits and directions, n normals and outputs");
    const int32_t *Hh = hit.data();
    const float *D = directions.data();
    const double *Nm = normals.data();
    double *A = ao.data(), *Bt = bent.data();
    nb::gil_scoped_release nogil;
    for (size_t q = 0; q < n; ++q) {
        int64_t free = 0;
        double bx = 0.0, by = 0.0, bz = 0.0;
        for (int64_t r = 0; r < rays; ++r) {
            const size_t k = q * rays + r;
            if (Hh[k] < 0) {
                free += 1;
                bx += D[k * 3];
                by += D[k * 3 + 1];
                bz += D[k * 3 + 2];
            }
        }
        A[q] = static_cast<double>(free) / static_cast<double>(rays);
        double ln = std::sqrt(bx * bx + by * by + bz * bz);
        if (free == 0 || ln == 0.0) {
            Bt[q * 3] = Nm[q * 3];
            Bt[q * 3 + 1] = Nm[q * 3 + 1];
            Bt[q * 3 + 2] = Nm[q * 3 + 2];
        } else {
            Bt[q * 3] = bx / ln;
            Bt[q * 3 + 1] = by / ln;
            Bt[q * 3 + 2] = bz / ln;
        }
    }
}

void distance(Arr<const int32_t, 1> hit, Arr<const double, 1> tfar, int64_t rays, double cap, Arr<double, 1> out) {
    const size_t n = out.shape(0);
    if (rays < 1 || hit.shape(0) != n * rays || tfar.shape(0) != n * rays)
        throw std::invalid_argument("distance: (n * rays) hits and distances");
    const int32_t *Hh = hit.data();
    const double *Tf = tfar.data();
    double *o = out.data();
    nb::gil_scoped_release nogil;
    for (size_t q = 0; q < n; ++q) {
        double acc = 0.0;
        for (int64_t r = 0; r < rays; ++r) {
            const size_t k = q * rays + r;
            acc += Hh[k] >= 0 ? std::min(Tf[k], cap) : cap;
        }
        o[q] = acc / (rays * cap);
    }
}

void curvature_sums(Arr<const double, 2> pos, Arr<const double, 2> nrm, Arr<const int64_t, 2> faces,
                    Arr<double, 2> sums) {
    const size_t nv = pos.shape(0), nf = faces.shape(0);
    if (nrm.shape(0) != nv || sums.shape(0) != nv || sums.shape(1) != 11 || faces.shape(1) != 3)
        throw std::invalid_argument("curvature_sums: positions, normals and sums (n, 11) per vertex");
    const int64_t *F = faces.data();
    for (size_t i = 0; i < nf * 3; ++i)
        if (F[i] < 0 || static_cast<size_t>(F[i]) >= nv) throw std::invalid_argument("faces: an index outside");
    const double *P = pos.data(), *Nn = nrm.data();
    double *S = sums.data();
    nb::gil_scoped_release nogil;
    for (size_t f = 0; f < nf; ++f)
        for (int corner = 0; corner < 6; ++corner) {
            const int64_t i = F[f * 3 + corner % 3], j = F[f * 3 + (corner % 3 + 1 + corner / 3) % 3];
            double ex = P[j * 3] - P[i * 3], ey = P[j * 3 + 1] - P[i * 3 + 1], ez = P[j * 3 + 2] - P[i * 3 + 2];
            double l2 = ex * ex + ey * ey + ez * ez;
            if (l2 == 0.0) continue;
            double k = ((Nn[j * 3] - Nn[i * 3]) * ex + (Nn[j * 3 + 1] - Nn[i * 3 + 1]) * ey +
                        (Nn[j * 3 + 2] - Nn[i * 3 + 2]) * ez) / l2;
            double nx = Nn[i * 3], ny = Nn[i * 3 + 1], nz = Nn[i * 3 + 2];
            double s = nz >= 0 ? 1.0 : -1.0;
            double a = -1.0 / (s + nz);
            double b = nx * ny * a;
            double u = ex * (1.0 + s * nx * nx * a) + ey * (s * b) + ez * (-s * nx);
            double v = ex * b + ey * (s + ny * ny * a) + ez * (-ny);
            double ln = u * u + v * v;
            if (ln == 0.0) continue;
            double uu = u * u / ln, uv = 2.0 * u * v / ln, vv = v * v / ln;
            double *r = S + i * 11;
            r[0] += uu * uu;
            r[1] += uu * uv;
            r[2] += uu * vv;
            r[3] += uv * uv;
            r[4] += uv * vv;
            r[5] += vv * vv;
            r[6] += uu * k;
            r[7] += uv * k;
            r[8] += vv * k;
            r[9] += k;
            r[10] += 1.0;
        }
}

void curvature_solve(Arr<const double, 2> first, Arr<const double, 2> second, Arr<double, 1> out) {
    const size_t n = out.shape(0);
    if (first.shape(0) != n || second.shape(0) != n || first.shape(1) != 11 || second.shape(1) != 11)
        throw std::invalid_argument("curvature_solve: two (n, 11) sums and an (n,) out");
    const double *A = first.data(), *Bs = second.data();
    double *o = out.data();
    nb::gil_scoped_release nogil;
    for (size_t i = 0; i < n; ++i) {
        double r[11];
        for (int k = 0; k < 11; ++k) r[k] = A[i * 11 + k] + Bs[i * 11 + k];
        double cnt = r[10];
        if (cnt == 0) {
            o[i] = 0.0;
            continue;
        }
        double m00 = r[0], m01 = r[1], m02 = r[2], m11 = r[3], m12 = r[4], m22 = r[5];
        double r0 = r[6], r1 = r[7], r2 = r[8];
        double det = m00 * (m11 * m22 - m12 * m12) - m01 * (m01 * m22 - m12 * m02) + m02 * (m01 * m12 - m11 * m02);
        if (std::abs(det) < 1e-9 * (cnt * cnt * cnt)) {
            o[i] = r[9] / cnt;
            continue;
        }
        double xa = (r0 * (m11 * m22 - m12 * m12) - m01 * (r1 * m22 - m12 * r2) + m02 * (r1 * m12 - m11 * r2)) / det;
        double xc = (m00 * (m11 * r2 - r1 * m12) - m01 * (m01 * r2 - r1 * m02) + r0 * (m01 * m12 - m11 * m02)) / det;
        o[i] = 0.5 * (xa + xc);
    }
}

// ------------------------------------------------------------------ MikkTSpace (normalkit.tangents; twin: tests/twins/mikk.py)
// The reference mikktspace.c's stages on flat arrays, float32 like it; the twin's docstring states the rules.
namespace mikk {

constexpr int64_t MARK_DEGENERATE = 1, QUAD_ONE_DEGEN_TRI = 2, GROUP_WITH_ANY = 4, ORIENT_PRESERVING = 8;
constexpr float FLT_MIN_ = 1.1754943508222875e-38f;

inline bool not_zero(float x) { return std::abs(x) > FLT_MIN_; }

inline float sqrt_f(float x) { return static_cast<float>(std::sqrt(static_cast<double>(x))); }

inline void normalize_if(float *v) {
    if (not_zero(v[0]) || not_zero(v[1]) || not_zero(v[2])) {
        float inv = 1.0f / sqrt_f(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        v[0] *= inv;
        v[1] *= inv;
        v[2] *= inv;
    }
}

inline void project(const float *src, const float *n, float *out) {
    float d = n[0] * src[0] + n[1] * src[1] + n[2] * src[2];
    float s0 = src[0], s1 = src[1], s2 = src[2];
    out[0] = s0 - d * n[0];
    out[1] = s1 - d * n[1];
    out[2] = s2 - d * n[2];
    normalize_if(out);
}

struct Mesh {
    const float *pos, *nrm, *uv;
    const int64_t *row;
    int64_t nc;
};

inline void diagonals2(const float *attr, int ncomp, const int64_t *row, int64_t o, float &d02, float &d13) {
    d02 = 0.0f;
    d13 = 0.0f;
    for (int c = 0; c < ncomp; ++c) {
        float a = attr[row[o + 2] * ncomp + c] - attr[row[o] * ncomp + c];
        float b = attr[row[o + 3] * ncomp + c] - attr[row[o + 1] * ncomp + c];
        d02 += a * a;
        d13 += b * b;
    }
}

inline float tex_area(const float *uv, const int64_t *first, const int64_t *tw, int64_t g) {
    int64_t i0 = first[tw[g * 3]], i1 = first[tw[g * 3 + 1]], i2 = first[tw[g * 3 + 2]];
    float a = (uv[i1 * 2] - uv[i0 * 2]) * (uv[i2 * 2 + 1] - uv[i0 * 2 + 1]) -
              (uv[i1 * 2 + 1] - uv[i0 * 2 + 1]) * (uv[i2 * 2] - uv[i0 * 2]);
    return std::abs(a);
}

inline void push_neighbours(const int64_t *nbr, int64_t t, int64_t k, std::vector<int64_t> &stack) {
    int64_t right = nbr[t * 3 + (k + 2) % 3];
    if (right >= 0) stack.push_back(right);
    int64_t left = nbr[t * 3 + k];
    if (left >= 0) stack.push_back(left);
}

}  // namespace mikk

int64_t mikktspace(Arr<const float, 2> pos_a, Arr<const float, 2> nrm_a, Arr<const float, 2> uv_a,
                   Arr<const int64_t, 1> row_a, Arr<const int64_t, 1> face_start_a, Arr<const int64_t, 1> face_size_a,
                   float threshold_cos, Arr<const int64_t, 1> wid_a, Arr<const int64_t, 1> first_a,
                   Arr<float, 2> ts_os_a, Arr<bool, 1> ts_orient_a) {
    using namespace mikk;
    const int64_t nrows = pos_a.shape(0), nc = row_a.shape(0), nf = face_start_a.shape(0), nverts = first_a.shape(0);
    if (pos_a.shape(1) != 3 || nrm_a.shape(0) != pos_a.shape(0) || nrm_a.shape(1) != 3 ||
        uv_a.shape(0) != pos_a.shape(0) || uv_a.shape(1) != 2 || face_size_a.shape(0) != face_start_a.shape(0) ||
        static_cast<int64_t>(wid_a.shape(0)) != nc || static_cast<int64_t>(ts_os_a.shape(0)) != nc ||
        ts_os_a.shape(1) != 3 || static_cast<int64_t>(ts_orient_a.shape(0)) != nc)
        throw std::invalid_argument("mikktspace: arrays of inconsistent shapes");
    const float *pos = pos_a.data(), *nrm = nrm_a.data(), *uv = uv_a.data();
    const int64_t *row = row_a.data(), *face_start = face_start_a.data(), *face_size = face_size_a.data();
    const int64_t *wid = wid_a.data(), *first = first_a.data();
    for (int64_t c = 0; c < nc; ++c)
        if (row[c] < 0 || row[c] >= nrows || wid[c] < 0 || wid[c] >= nverts)
            throw std::invalid_argument("mikktspace: a corner index outside its arrays");
    for (int64_t v = 0; v < nverts; ++v)
        if (first[v] < 0 || first[v] >= nrows) throw std::invalid_argument("mikktspace: first outside the rows");
    for (int64_t f = 0; f < nf; ++f)
        if ((face_size[f] != 3 && face_size[f] != 4) || face_start[f] < 0 || face_start[f] + face_size[f] > nc)
            throw std::invalid_argument("mikktspace: faces of 3 or 4 corners inside the corners");
    float *ts_os = ts_os_a.data();
    bool *ts_orient = ts_orient_a.data();
    nb::gil_scoped_release nogil;

    // split faces
    int64_t ntri = 0;
    for (int64_t f = 0; f < nf; ++f) ntri += face_size[f] == 3 ? 1 : 2;
    std::vector<int64_t> tri_c(ntri * 3), org(ntri), vnum(ntri * 3);
    {
        int64_t t = 0;
        for (int64_t f = 0; f < nf; ++f) {
            const int64_t o = face_start[f];
            if (face_size[f] == 3) {
                for (int k = 0; k < 3; ++k) {
                    tri_c[t * 3 + k] = o + k;
                    vnum[t * 3 + k] = k;
                }
                org[t] = f;
                t += 1;
                continue;
            }
            float d02, d13;
            diagonals2(uv, 2, row, o, d02, d13);
            bool diag02;
            if (d02 < d13)
                diag02 = true;
            else if (d13 < d02)
                diag02 = false;
            else {
                float p02, p13;
                diagonals2(pos, 3, row, o, p02, p13);
                diag02 = !(p13 < p02);
            }
            const int la[3] = {0, 1, diag02 ? 2 : 3}, lb[3] = {diag02 ? 0 : 1, 2, 3};
            for (int k = 0; k < 3; ++k) {
                tri_c[t * 3 + k] = o + la[k];
                vnum[t * 3 + k] = la[k];
                tri_c[(t + 1) * 3 + k] = o + lb[k];
                vnum[(t + 1) * 3 + k] = lb[k];
            }
            org[t] = f;
            org[t + 1] = f;
            t += 2;
        }
    }
    // classify
    std::vector<int64_t> flag(ntri, 0);
    int64_t ndeg = 0;
    auto same_pos = [&](int64_t a, int64_t b) {
        return pos[a * 3] == pos[b * 3] && pos[a * 3 + 1] == pos[b * 3 + 1] && pos[a * 3 + 2] == pos[b * 3 + 2];
    };
    for (int64_t t = 0; t < ntri; ++t) {
        int64_t a = row[tri_c[t * 3]], b = row[tri_c[t * 3 + 1]], c = row[tri_c[t * 3 + 2]];
        if (same_pos(a, b) || same_pos(a, c) || same_pos(b, c)) {
            flag[t] |= MARK_DEGENERATE;
            ndeg += 1;
        }
    }
    for (int64_t t = 0; t < ntri - 1;) {
        if (org[t] == org[t + 1]) {
            bool da = (flag[t] & MARK_DEGENERATE) != 0, db = (flag[t + 1] & MARK_DEGENERATE) != 0;
            if (da != db) {
                flag[t] |= QUAD_ONE_DEGEN_TRI;
                flag[t + 1] |= QUAD_ONE_DEGEN_TRI;
            }
            t += 2;
        } else {
            t += 1;
        }
    }
    const int64_t ng = ntri - ndeg;
    std::vector<int64_t> good, bad;
    good.reserve(ng);
    bad.reserve(ndeg);
    for (int64_t t = 0; t < ntri; ++t) (flag[t] & MARK_DEGENERATE ? bad : good).push_back(t);
    // triangle info
    std::vector<int64_t> tw(ng * 3), gflag(ng);
    std::vector<float> vos(ng * 3, 0.0f), vot(ng * 3, 0.0f), mags(ng, 0.0f), magt(ng, 0.0f);
    parallel_blocks((ng + 4095) / 4096, [&](int64_t blk) {
        for (int64_t g = blk * 4096; g < std::min(ng, (blk + 1) * 4096); ++g) {
            const int64_t t = good[g];
            for (int k = 0; k < 3; ++k) tw[g * 3 + k] = wid[tri_c[t * 3 + k]];
            gflag[g] = flag[t] | GROUP_WITH_ANY;
            const int64_t i0 = first[tw[g * 3]], i1 = first[tw[g * 3 + 1]], i2 = first[tw[g * 3 + 2]];
            float t21x = uv[i1 * 2] - uv[i0 * 2], t21y = uv[i1 * 2 + 1] - uv[i0 * 2 + 1];
            float t31x = uv[i2 * 2] - uv[i0 * 2], t31y = uv[i2 * 2 + 1] - uv[i0 * 2 + 1];
            float area = t21x * t31y - t21y * t31x;
            float os_[3], ot_[3];
            for (int k = 0; k < 3; ++k) {
                float d1 = pos[i1 * 3 + k] - pos[i0 * 3 + k], d2 = pos[i2 * 3 + k] - pos[i0 * 3 + k];
                os_[k] = t31y * d1 - t21y * d2;
                ot_[k] = -t31x * d1 + t21x * d2;
            }
            if (area > 0) gflag[g] |= ORIENT_PRESERVING;
            if (not_zero(area)) {
                float abs_area = std::abs(area);
                float len_os = sqrt_f(os_[0] * os_[0] + os_[1] * os_[1] + os_[2] * os_[2]);
                float len_ot = sqrt_f(ot_[0] * ot_[0] + ot_[1] * ot_[1] + ot_[2] * ot_[2]);
                float sgn = (gflag[g] & ORIENT_PRESERVING) ? 1.0f : -1.0f;
                if (not_zero(len_os))
                    for (int k = 0; k < 3; ++k) vos[g * 3 + k] = (sgn / len_os) * os_[k];
                if (not_zero(len_ot))
                    for (int k = 0; k < 3; ++k) vot[g * 3 + k] = (sgn / len_ot) * ot_[k];
                float mag_s = len_os / abs_area, mag_t = len_ot / abs_area;
                mags[g] = mag_s;
                magt[g] = mag_t;
                if (not_zero(mag_s) && not_zero(mag_t)) gflag[g] &= ~GROUP_WITH_ANY;
            }
        }
    });
    for (int64_t g = 0; g < ng - 1;) {
        const int64_t ta = good[g], tb = good[g + 1];
        if (org[ta] == org[tb]) {
            bool oa = (gflag[g] & ORIENT_PRESERVING) != 0, ob = (gflag[g + 1] & ORIENT_PRESERVING) != 0;
            if (oa != ob) {
                bool choose_first = (gflag[g + 1] & GROUP_WITH_ANY) != 0 ||
                                    tex_area(uv, first, tw.data(), g) >= tex_area(uv, first, tw.data(), g + 1);
                int64_t src = choose_first ? g : g + 1, dst = choose_first ? g + 1 : g;
                gflag[dst] = (gflag[dst] & ~ORIENT_PRESERVING) | (gflag[src] & ORIENT_PRESERVING);
            }
            g += 2;
        } else {
            g += 1;
        }
    }
    // neighbours: per vertex its triangles in order; each lower vertex pairs its edges
    std::vector<int64_t> count(nverts + 1, 0), star(3 * ng), nbr(ng * 3, -1);
    for (int64_t g = 0; g < ng; ++g)
        for (int k = 0; k < 3; ++k) count[tw[g * 3 + k] + 1] += 1;
    for (int64_t v = 0; v < nverts; ++v) count[v + 1] += count[v];
    {
        std::vector<int64_t> fill(count.begin(), count.end() - 1);
        for (int64_t g = 0; g < ng; ++g)
            for (int k = 0; k < 3; ++k) star[fill[tw[g * 3 + k]]++] = g;
    }
    const int64_t nblocks = std::max<int64_t>(1, std::min<int64_t>(nverts, 256));
    parallel_blocks(nblocks, [&](int64_t blk) {
        std::vector<int64_t> buf;
        for (int64_t lo = blk * nverts / nblocks; lo < (blk + 1) * nverts / nblocks; ++lo) {
            buf.clear();
            for (int64_t q = count[lo]; q < count[lo + 1]; ++q) {
                const int64_t f = star[q];
                for (int e = 0; e < 3; ++e) {
                    int64_t a = tw[f * 3 + e], b = tw[f * 3 + (e + 1) % 3];
                    if ((a == lo && b > lo) || (b == lo && a > lo)) buf.push_back(f * 4 + e);
                }
            }
            const size_t n = buf.size();
            for (size_t i = 0; i < n; ++i) {
                const int64_t f = buf[i] / 4, ea = buf[i] % 4;
                if (nbr[f * 3 + ea] != -1) continue;
                const int64_t a0 = tw[f * 3 + ea], a1 = tw[f * 3 + (ea + 1) % 3];
                for (size_t j = i + 1; j < n; ++j) {
                    const int64_t t2 = buf[j] / 4, eb = buf[j] % 4;
                    const int64_t b0 = tw[t2 * 3 + eb], b1 = tw[t2 * 3 + (eb + 1) % 3];
                    if (b0 == a1 && b1 == a0 && nbr[t2 * 3 + eb] == -1) {
                        nbr[f * 3 + ea] = t2;
                        nbr[t2 * 3 + eb] = f;
                        break;
                    }
                }
            }
        }
    });
    // groups (Build4RuleGroups with an explicit stack)
    std::vector<int64_t> assigned(ng * 3, -1), grp_rep, grp_start, members;
    std::vector<char> grp_orient;
    grp_rep.reserve(3 * ng);
    grp_start.reserve(3 * ng + 1);
    members.reserve(3 * ng);
    {
        std::vector<int64_t> stack;
        for (int64_t f = 0; f < ng; ++f) {
            if (gflag[f] & GROUP_WITH_ANY) continue;
            for (int i = 0; i < 3; ++i) {
                if (assigned[f * 3 + i] != -1) continue;
                const int64_t gid = static_cast<int64_t>(grp_rep.size());
                grp_rep.push_back(tw[f * 3 + i]);
                const bool orient = (gflag[f] & ORIENT_PRESERVING) != 0;
                grp_orient.push_back(orient);
                grp_start.push_back(static_cast<int64_t>(members.size()));
                members.push_back(f);
                assigned[f * 3 + i] = gid;
                stack.clear();
                push_neighbours(nbr.data(), f, i, stack);
                while (!stack.empty()) {
                    const int64_t t = stack.back();
                    stack.pop_back();
                    const int64_t rep = grp_rep[gid];
                    const int64_t k = tw[t * 3] == rep ? 0 : (tw[t * 3 + 1] == rep ? 1 : 2);
                    if (assigned[t * 3 + k] != -1) continue;
                    if (gflag[t] & GROUP_WITH_ANY)
                        if (assigned[t * 3] == -1 && assigned[t * 3 + 1] == -1 && assigned[t * 3 + 2] == -1)
                            gflag[t] = (gflag[t] & ~ORIENT_PRESERVING) | (orient ? ORIENT_PRESERVING : 0);
                    if (((gflag[t] & ORIENT_PRESERVING) != 0) != orient) continue;
                    members.push_back(t);
                    assigned[t * 3 + k] = gid;
                    push_neighbours(nbr.data(), t, k, stack);
                }
            }
        }
        grp_start.push_back(static_cast<int64_t>(members.size()));
    }
    const int64_t ngroups = static_cast<int64_t>(grp_rep.size()), nm = static_cast<int64_t>(members.size());
    // phase A: each member's sub-group space, in parallel over blocks of groups
    std::vector<float> sp_s(nm * 3), sp_t(nm * 3), sp_ms(nm), sp_mt(nm);
    int64_t kmax = 1;
    for (int64_t gid = 0; gid < ngroups; ++gid) kmax = std::max(kmax, grp_start[gid + 1] - grp_start[gid]);
    const int64_t gblocks = std::max<int64_t>(1, std::min<int64_t>(ngroups, 8 * thread_count()));
    parallel_blocks(gblocks, [&](int64_t blk) {
        float n[3], e1[3], e2[3], res_s[3], res_t[3];
        std::vector<float> ps(kmax * 3), pt(kmax * 3), sub_s(kmax * 3), sub_t(kmax * 3), sub_ms(kmax), sub_mt(kmax);
        std::vector<int64_t> by_tri(kmax), sel(kmax), sub_sel(kmax * kmax), sub_len(kmax, 0);
        for (int64_t gid = blk * ngroups / gblocks; gid < (blk + 1) * ngroups / gblocks; ++gid) {
            const int64_t g0 = grp_start[gid], k_ = grp_start[gid + 1] - g0;
            const int64_t *mem = members.data() + g0;
            const int64_t rep = grp_rep[gid];
            for (int k = 0; k < 3; ++k) n[k] = nrm[first[rep] * 3 + k];
            for (int64_t m = 0; m < k_; ++m) {
                project(&vos[mem[m] * 3], n, &ps[m * 3]);
                project(&vot[mem[m] * 3], n, &pt[m * 3]);
            }
            for (int64_t m = 0; m < k_; ++m) {
                by_tri[m] = m;
                for (int64_t j = m; j > 0 && mem[by_tri[j - 1]] > mem[by_tri[j]]; --j) std::swap(by_tri[j - 1], by_tri[j]);
            }
            int64_t nsub = 0, full = -1;
            for (int64_t m = 0; m < k_; ++m) {
                const int64_t f = mem[m];
                int64_t cnt = 0;
                for (int64_t q = 0; q < k_; ++q) {
                    const int64_t m2 = by_tri[q], t = mem[m2];
                    const bool anyf = ((gflag[f] | gflag[t]) & GROUP_WITH_ANY) != 0;
                    const float cs = ps[m * 3] * ps[m2 * 3] + ps[m * 3 + 1] * ps[m2 * 3 + 1] + ps[m * 3 + 2] * ps[m2 * 3 + 2];
                    const float ct = pt[m * 3] * pt[m2 * 3] + pt[m * 3 + 1] * pt[m2 * 3 + 1] + pt[m * 3 + 2] * pt[m2 * 3 + 2];
                    if (anyf || org[good[f]] == org[good[t]] || (cs > threshold_cos && ct > threshold_cos)) sel[cnt++] = m2;
                }
                int64_t found = cnt == k_ ? full : -1;
                for (int64_t s_ = 0; s_ < (found < 0 ? nsub : 0); ++s_) {
                    if (sub_len[s_] != cnt) continue;
                    bool same = true;
                    for (int64_t q = 0; q < cnt; ++q)
                        if (sub_sel[s_ * kmax + q] != sel[q]) {
                            same = false;
                            break;
                        }
                    if (same) {
                        found = s_;
                        break;
                    }
                }
                if (found < 0) {
                    found = nsub++;
                    sub_len[found] = cnt;
                    for (int64_t q = 0; q < cnt; ++q) sub_sel[found * kmax + q] = sel[q];
                    // EvalTspace over the selection
                    for (int k = 0; k < 3; ++k) res_s[k] = res_t[k] = 0.0f;
                    float ms = 0.0f, mt = 0.0f, angle_sum = 0.0f;
                    for (int64_t q = 0; q < cnt; ++q) {
                        const int64_t mm = sel[q], t = mem[mm];
                        if (gflag[t] & GROUP_WITH_ANY) continue;
                        const int64_t i = tw[t * 3] == rep ? 0 : (tw[t * 3 + 1] == rep ? 1 : 2);
                        const int64_t c0 = first[tw[t * 3 + (i + 2) % 3]], c1 = first[tw[t * 3 + i]],
                                      c2 = first[tw[t * 3 + (i + 1) % 3]];
                        for (int k = 0; k < 3; ++k) {
                            e1[k] = pos[c0 * 3 + k] - pos[c1 * 3 + k];
                            e2[k] = pos[c2 * 3 + k] - pos[c1 * 3 + k];
                        }
                        project(e1, n, e1);
                        project(e2, n, e2);
                        float fc = e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2];
                        fc = std::min(std::max(fc, -1.0f), 1.0f);
                        const float ang = static_cast<float>(std::acos(static_cast<double>(fc)));
                        for (int k = 0; k < 3; ++k) {
                            res_s[k] += ang * ps[mm * 3 + k];
                            res_t[k] += ang * pt[mm * 3 + k];
                        }
                        ms += ang * mags[t];
                        mt += ang * magt[t];
                        angle_sum += ang;
                    }
                    normalize_if(res_s);
                    normalize_if(res_t);
                    if (angle_sum > 0) {
                        ms /= angle_sum;
                        mt /= angle_sum;
                    }
                    for (int k = 0; k < 3; ++k) {
                        sub_s[found * 3 + k] = res_s[k];
                        sub_t[found * 3 + k] = res_t[k];
                    }
                    sub_ms[found] = ms;
                    sub_mt[found] = mt;
                    if (cnt == k_) full = found;
                }
                for (int k = 0; k < 3; ++k) {
                    sp_s[(g0 + m) * 3 + k] = sub_s[found * 3 + k];
                    sp_t[(g0 + m) * 3 + k] = sub_t[found * 3 + k];
                }
                sp_ms[g0 + m] = sub_ms[found];
                sp_mt[g0 + m] = sub_mt[found];
            }
        }
    });
    // phase B: write each member's space into its face corner (averaged where a quad's halves share it)
    for (int64_t c = 0; c < nc; ++c) {
        ts_os[c * 3] = 1.0f;
        ts_os[c * 3 + 1] = 0.0f;
        ts_os[c * 3 + 2] = 0.0f;
        ts_orient[c] = false;
    }
    auto slot_of = [&](int64_t f, int64_t gid) {
        const int64_t i = assigned[f * 3] == gid ? 0 : (assigned[f * 3 + 1] == gid ? 1 : 2);
        return face_start[org[good[f]]] + vnum[good[f] * 3 + i];
    };
    if (ntri == 0 || org[ntri - 1] == ntri - 1) {  // triangles only: disjoint writes
        for (int64_t gid = 0; gid < ngroups; ++gid)
            for (int64_t q = grp_start[gid]; q < grp_start[gid + 1]; ++q) {
                const int64_t slot = slot_of(members[q], gid);
                for (int k = 0; k < 3; ++k) ts_os[slot * 3 + k] = sp_s[q * 3 + k];
                ts_orient[slot] = grp_orient[gid];
            }
    } else {
        std::vector<float> ts_ot(nc * 3, 0.0f), ts_ms(nc, 1.0f), ts_mt(nc, 1.0f);
        for (int64_t c = 0; c < nc; ++c) ts_ot[c * 3 + 1] = 1.0f;
        std::vector<int64_t> ts_cnt(nc, 0);
        float res_s[3], res_t[3];
        for (int64_t gid = 0; gid < ngroups; ++gid)
            for (int64_t q = grp_start[gid]; q < grp_start[gid + 1]; ++q) {
                const int64_t slot = slot_of(members[q], gid);
                if (ts_cnt[slot] == 1) {
                    const bool same = ts_ms[slot] == sp_ms[q] && ts_mt[slot] == sp_mt[q] &&
                                      ts_os[slot * 3] == sp_s[q * 3] && ts_os[slot * 3 + 1] == sp_s[q * 3 + 1] &&
                                      ts_os[slot * 3 + 2] == sp_s[q * 3 + 2] && ts_ot[slot * 3] == sp_t[q * 3] &&
                                      ts_ot[slot * 3 + 1] == sp_t[q * 3 + 1] && ts_ot[slot * 3 + 2] == sp_t[q * 3 + 2];
                    if (!same) {
                        for (int k = 0; k < 3; ++k) {
                            res_s[k] = ts_os[slot * 3 + k] + sp_s[q * 3 + k];
                            res_t[k] = ts_ot[slot * 3 + k] + sp_t[q * 3 + k];
                        }
                        normalize_if(res_s);
                        normalize_if(res_t);
                        for (int k = 0; k < 3; ++k) {
                            ts_os[slot * 3 + k] = res_s[k];
                            ts_ot[slot * 3 + k] = res_t[k];
                        }
                        ts_ms[slot] = 0.5f * (ts_ms[slot] + sp_ms[q]);
                        ts_mt[slot] = 0.5f * (ts_mt[slot] + sp_mt[q]);
                    }
                    ts_cnt[slot] = 2;
                } else {
                    for (int k = 0; k < 3; ++k) {
                        ts_os[slot * 3 + k] = sp_s[q * 3 + k];
                        ts_ot[slot * 3 + k] = sp_t[q * 3 + k];
                    }
                    ts_ms[slot] = sp_ms[q];
                    ts_mt[slot] = sp_mt[q];
                    ts_cnt[slot] = 1;
                }
                ts_orient[slot] = grp_orient[gid];
            }
    }
    // degenerate triangles copy from the first good corner with the same welded vertex
    std::vector<int64_t> first_good(nverts, -1);
    for (int64_t g = 0; g < ng; ++g)
        for (int k = 0; k < 3; ++k)
            if (first_good[tw[g * 3 + k]] < 0) first_good[tw[g * 3 + k]] = 3 * g + k;
    auto copy_space = [&](int64_t dst, int64_t src) {
        for (int k = 0; k < 3; ++k) ts_os[dst * 3 + k] = ts_os[src * 3 + k];
        ts_orient[dst] = ts_orient[src];
    };
    for (int64_t bi = 0; bi < ndeg; ++bi) {
        const int64_t t = bad[bi];
        if (flag[t] & QUAD_ONE_DEGEN_TRI) continue;
        for (int k = 0; k < 3; ++k) {
            const int64_t j = first_good[wid[tri_c[t * 3 + k]]];
            if (j >= 0) {
                const int64_t sg = j / 3, sk = j % 3;
                copy_space(face_start[org[t]] + vnum[t * 3 + k], face_start[org[good[sg]]] + vnum[good[sg] * 3 + sk]);
            }
        }
    }
    for (int64_t g = 0; g < ng; ++g) {  // the missing corner of a quad whose other half is degenerate
        const int64_t t = good[g];
        if ((flag[t] & QUAD_ONE_DEGEN_TRI) == 0) continue;
        const int64_t bits = (1ll << vnum[t * 3]) | (1ll << vnum[t * 3 + 1]) | (1ll << vnum[t * 3 + 2]);
        int64_t missing = 0;
        if ((bits & 2) == 0)
            missing = 1;
        else if ((bits & 4) == 0)
            missing = 2;
        else if ((bits & 8) == 0)
            missing = 3;
        const int64_t o = face_start[org[t]], dp = o + missing;
        for (int k = 0; k < 3; ++k) {
            const int64_t sp_ = o + vnum[t * 3 + k];
            if (same_pos(row[sp_], row[dp])) {
                copy_space(dp, sp_);
                break;
            }
        }
    }
    return ndeg;
}

}  // namespace

NB_MODULE(_native, m) {
    using nb::arg;
    m.doc() = "normalkit's compiled kernels (native/kernels.cpp; regenerate this stub: python -m nanobind.stubgen "
              "-m normalkit._native -o src/normalkit/_native.pyi)";
    m.def("normals", &normals, arg("height"), arg("scale"), arg("wrap"), arg("derivative"), arg("smoothing"),
          arg("strength"), arg("flip"), arg("min_z"), arg("maxv"), arg("seed"), arg("blocks"), arg("out"),
          "Normals from height into out (float32, or quantised uint8/uint16)");
    m.def("gradient", &gradient, arg("height"), arg("scale"), arg("wrap"), arg("derivative"), arg("smoothing"),
          arg("weight"), arg("blocks"), arg("acc"), "acc[..., 0] += weight * dh/dx, acc[..., 1] += weight * dh/drow");
    m.def("encode", &encode, arg("vectors"), arg("maxv"), arg("seed"), arg("flip"), arg("out"),
          "Quantise (H, W, C) float32 vectors into uint8/uint16 out");
    m.def("renormalize", &renormalize, arg("vectors"), arg("out"),
          "out = n / |n| per vector, (0, 0, 1) for zero vectors");
    m.def("encode_bc5", &encode_bc5, arg("vectors"), arg("flip"), arg("quality"), arg("out"), arg("angles"),
          "BC5 blocks of (H, W, 3) vectors into out; angles (H, W) or (0, 0)");
    m.def("bits_histogram", &bits_histogram, arg("bits"), arg("high"), arg("counts"),
          "Counts of float32 bit patterns in IEEE order (the radix select)");
    m.def("over_background", &over_background, arg("frame"), arg("background"), arg("out"),
          "Premultiplied RGBA to straight alpha, or over a background colour");
    m.def("weld", &weld, arg("rows"), arg("ids"), arg("first"),
          "Unique rows of (n, k) float32 (-0.0 made +0.0): ids by first appearance, the first row of each; the count");
    m.def("lengyel", &lengyel, arg("positions"), arg("normals"), arg("uvs"), arg("faces"), arg("out"),
          "Lengyel's per-vertex tangents (n, 4) of an indexed triangle mesh");
    m.def("ambient_occlusion", &ambient_occlusion, arg("height"), arg("cos_d"), arg("sin_d"), arg("radius"),
          arg("wrap"), arg("out"), "Horizon-based AO of a height field (float64), per texel");
    m.def("bake_surface", &bake_surface, "The low-poly interpolated as the vertex stage does, and each sample's ray");
    m.def("bake_normal_at", &bake_normal_at, "Unit interpolated high-poly normals at hits (misses skipped)");
    m.def("bake_to_tangent", &bake_to_tangent, "m = [T B N]^-1 n_high by Cramer's rule, normalised");
    m.def("bake_normalize", &bake_normalize, "out = acc / |acc| where covered and |acc| > 0");
    m.def("bake_hit_values", &bake_hit_values, "Height along the ray axis and interpolated curvature at hits");
    m.def("bake_scatter_add", &bake_scatter_add, "acc[idx] += values (no repeated index within a call)");
    m.def("bake_mean", &bake_mean, "out = acc / count where covered");
    m.def("rasterize", &rasterize, "Triangles in UV space: triangle, barycentrics, distance, coverage count per texel");
    m.def("closest", &closest, "The closest point among candidate triangles: (triangle, barycentrics) per point");
    m.def("hemisphere", &hemisphere, "Cosine-weighted rays about each normal (stratified, seeded per sample)");
    m.def("occlusion", &occlusion, "The unoccluded share of each sample's rays and their mean direction");
    m.def("distance", &distance, "The mean of min(distance, cap) over each sample's rays, over cap");
    m.def("curvature_sums", &curvature_sums, "Per vertex, the normal equations of the shape operator's fit");
    m.def("curvature_solve", &curvature_solve, "Mean curvature per vertex from the two halves' sums");
    m.def("mikktspace", &mikktspace, "MikkTSpace tangent and orientation of every face corner; the degenerate count");
    m.def("threads", &thread_count, "Threads a kernel uses (set_threads, else NORMALKIT_THREADS, else the CPU count)");
    m.def("set_threads", [](int n) { chosen_threads = n > 0 ? n : 0; }, arg("n"),
          "Threads the kernels called from this thread use from now on (0: NORMALKIT_THREADS or the CPU count)");
}
