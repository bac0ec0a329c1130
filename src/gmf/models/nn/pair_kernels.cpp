// SPDX-License-Identifier: MIT
#include "gmf/models/nn/pair_kernels.hpp"

#include <immintrin.h>

#include <algorithm>
#include <cmath>

namespace gmf::models::kernels {

namespace {

// Rounding as torch's kernels: its norm over the last dimension accumulates acc + x² with a fused
// multiply-add on CPUs with AVX2 + FMA (its AVX2 kernels are built with -mfma), so
// ‖d‖ = sqrt(fma(dz, dz, fma(dy, dy, dx·dx))); on other CPUs its default kernel rounds each product
// and sum. The elementwise steps of β (subtract, square, divide, 1 − x, max 0) are separate torch
// kernels: no fusion there, and none here.
bool pair_kernels_have_avx2() {
    static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    return has;
}

inline float pair_distance_scalar(const PointsSoA& p, int64_t i, int64_t j) {
    const float dx = p.x[i] - p.x[j];
    const float dy = p.y[i] - p.y[j];
    const float dz = p.z[i] - p.z[j];
    return std::sqrt(dx * dx + dy * dy + dz * dz);
}

// The tails of the AVX2 loops, rounded as the vector lanes are.
__attribute__((target("avx2,fma"))) inline float pair_distance_fma(const PointsSoA& p, int64_t i,
                                                                   int64_t j) {
    const float dx = p.x[i] - p.x[j];
    const float dy = p.y[i] - p.y[j];
    const float dz = p.z[i] - p.z[j];
    return std::sqrt(std::fma(dz, dz, std::fma(dy, dy, dx * dx)));
}

inline float pair_beta_scalar(float dp, float dq, float sigma_d2) {
    const float diff = dp - dq;
    const float b = 1.0f - diff * diff / sigma_d2;
    return b > 0.0f ? b : 0.0f;
}

__attribute__((target("avx2,fma"))) inline __m256 pair_distance8(const PointsSoA& p, __m256 xi,
                                                                 __m256 yi, __m256 zi, int64_t j) {
    const __m256 dx = _mm256_sub_ps(xi, _mm256_loadu_ps(p.x.data() + j));
    const __m256 dy = _mm256_sub_ps(yi, _mm256_loadu_ps(p.y.data() + j));
    const __m256 dz = _mm256_sub_ps(zi, _mm256_loadu_ps(p.z.data() + j));
    const __m256 ss = _mm256_fmadd_ps(dz, dz, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dx, dx)));
    return _mm256_sqrt_ps(ss);
}

__attribute__((target("avx2,fma"))) inline __m256 pair_beta8(__m256 dp, __m256 dq, __m256 s2) {
    const __m256 diff = _mm256_sub_ps(dp, dq);
    const __m256 b =
        _mm256_sub_ps(_mm256_set1_ps(1.0f), _mm256_div_ps(_mm256_mul_ps(diff, diff), s2));
    return _mm256_max_ps(b, _mm256_setzero_ps());
}

__attribute__((target("avx2,fma"))) void distance_row_avx2(const PointsSoA& p, int64_t i,
                                                           float* out) {
    const int64_t n = p.size();
    const __m256 xi = _mm256_set1_ps(p.x[i]), yi = _mm256_set1_ps(p.y[i]),
                 zi = _mm256_set1_ps(p.z[i]);
    int64_t j = 0;
    for (; j + 8 <= n; j += 8) _mm256_storeu_ps(out + j, pair_distance8(p, xi, yi, zi, j));
    for (; j < n; ++j) out[j] = pair_distance_fma(p, i, j);
}

__attribute__((target("avx2,fma"))) void compatibility_row_avx2(const PointsSoA& src,
                                                                const PointsSoA& tgt, int64_t i,
                                                                float sigma_d2, float* out) {
    const int64_t n = src.size();
    const __m256 pxi = _mm256_set1_ps(src.x[i]), pyi = _mm256_set1_ps(src.y[i]),
                 pzi = _mm256_set1_ps(src.z[i]);
    const __m256 qxi = _mm256_set1_ps(tgt.x[i]), qyi = _mm256_set1_ps(tgt.y[i]),
                 qzi = _mm256_set1_ps(tgt.z[i]);
    const __m256 s2 = _mm256_set1_ps(sigma_d2);
    int64_t j = 0;
    for (; j + 8 <= n; j += 8) {
        const __m256 dp = pair_distance8(src, pxi, pyi, pzi, j);
        const __m256 dq = pair_distance8(tgt, qxi, qyi, qzi, j);
        _mm256_storeu_ps(out + j, pair_beta8(dp, dq, s2));
    }
    for (; j < n; ++j) {
        out[j] =
            pair_beta_scalar(pair_distance_fma(src, i, j), pair_distance_fma(tgt, i, j), sigma_d2);
    }
}

// For each 8-bit mask, the lanes of its set bits in order (then zeros): the shuffle that packs
// the selected lanes of a vector to its front.
struct PairLeftPack {
    alignas(32) int32_t lanes[256][8];
    PairLeftPack() {
        for (int m = 0; m < 256; ++m) {
            int k = 0;
            for (int b = 0; b < 8; ++b) {
                if (m & (1 << b)) lanes[m][k++] = b;
            }
            while (k < 8) lanes[m][k++] = 0;
        }
    }
};

const PairLeftPack& pair_left_pack() {
    static const PairLeftPack table;
    return table;
}

// compatibility_row fused with the selection of β > 0, without branches: each step of 8 pairs
// stores its selected entries packed to the front (a permute by the mask) and advances by their
// count. col_out and val_out hold n + 8 entries; returns how many were written.
__attribute__((target("avx2,fma"))) int64_t compatibility_row_sparse_avx2(const PointsSoA& src,
                                                                          const PointsSoA& tgt,
                                                                          int64_t i, float sigma_d2,
                                                                          int32_t* col_out,
                                                                          float* val_out) {
    const int64_t n = src.size();
    const PairLeftPack& pack = pair_left_pack();
    const __m256 pxi = _mm256_set1_ps(src.x[i]), pyi = _mm256_set1_ps(src.y[i]),
                 pzi = _mm256_set1_ps(src.z[i]);
    const __m256 qxi = _mm256_set1_ps(tgt.x[i]), qyi = _mm256_set1_ps(tgt.y[i]),
                 qzi = _mm256_set1_ps(tgt.z[i]);
    const __m256 s2 = _mm256_set1_ps(sigma_d2);
    const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    int64_t count = 0;
    int64_t j = 0;
    for (; j + 8 <= n; j += 8) {
        const __m256 dp = pair_distance8(src, pxi, pyi, pzi, j);
        const __m256 dq = pair_distance8(tgt, qxi, qyi, qzi, j);
        const __m256 beta = pair_beta8(dp, dq, s2);
        const int mask = _mm256_movemask_ps(_mm256_cmp_ps(beta, _mm256_setzero_ps(), _CMP_GT_OQ));
        const __m256i perm = _mm256_load_si256(reinterpret_cast<const __m256i*>(pack.lanes[mask]));
        const __m256i idx = _mm256_add_epi32(iota, _mm256_set1_epi32(static_cast<int32_t>(j)));
        _mm256_storeu_ps(val_out + count, _mm256_permutevar8x32_ps(beta, perm));
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(col_out + count),
                            _mm256_permutevar8x32_epi32(idx, perm));
        count += __builtin_popcount(static_cast<unsigned>(mask));
    }
    for (; j < n; ++j) {
        const float beta =
            pair_beta_scalar(pair_distance_fma(src, i, j), pair_distance_fma(tgt, i, j), sigma_d2);
        if (beta > 0.0f) {
            col_out[count] = static_cast<int32_t>(j);
            val_out[count] = beta;
            ++count;
        }
    }
    return count;
}

__attribute__((target("avx2,fma"))) void residual_row_avx2(const float* px, const float* py,
                                                           const float* pz, const PointsSoA& q,
                                                           float* out) {
    const int64_t n = q.size();
    int64_t j = 0;
    for (; j + 8 <= n; j += 8) {
        const __m256 dx = _mm256_sub_ps(_mm256_loadu_ps(px + j), _mm256_loadu_ps(q.x.data() + j));
        const __m256 dy = _mm256_sub_ps(_mm256_loadu_ps(py + j), _mm256_loadu_ps(q.y.data() + j));
        const __m256 dz = _mm256_sub_ps(_mm256_loadu_ps(pz + j), _mm256_loadu_ps(q.z.data() + j));
        _mm256_storeu_ps(out + j, _mm256_sqrt_ps(_mm256_fmadd_ps(
                                      dz, dz, _mm256_fmadd_ps(dy, dy, _mm256_mul_ps(dx, dx)))));
    }
    for (; j < n; ++j) {
        const float dx = px[j] - q.x[j], dy = py[j] - q.y[j], dz = pz[j] - q.z[j];
        out[j] = std::sqrt(std::fma(dz, dz, std::fma(dy, dy, dx * dx)));
    }
}

// Whether some j in [begin, end) scores higher than s_i within the radius; it returns at the
// first such j, so a suppressed point (most of them) stops early.
__attribute__((target("avx2,fma"))) bool suppressed_avx2(const PointsSoA& p, const float* scores,
                                                         int64_t i, float radius, int64_t begin,
                                                         int64_t end) {
    const __m256 xi = _mm256_set1_ps(p.x[i]), yi = _mm256_set1_ps(p.y[i]),
                 zi = _mm256_set1_ps(p.z[i]);
    const __m256 si = _mm256_set1_ps(scores[i]);
    const __m256 r = _mm256_set1_ps(radius);
    int64_t j = begin;
    for (; j + 8 <= end; j += 8) {
        const __m256 higher = _mm256_cmp_ps(_mm256_loadu_ps(scores + j), si, _CMP_GT_OQ);
        if (_mm256_movemask_ps(higher) == 0) continue;
        const __m256 near = _mm256_cmp_ps(pair_distance8(p, xi, yi, zi, j), r, _CMP_LT_OQ);
        if (_mm256_movemask_ps(_mm256_and_ps(higher, near)) != 0) return true;
    }
    for (; j < end; ++j) {
        if (scores[j] > scores[i] && pair_distance_fma(p, i, j) < radius) return true;
    }
    return false;
}

}  // namespace

PointsSoA to_soa(const float* xyz, int64_t n) {
    PointsSoA p;
    p.x.resize(static_cast<size_t>(n));
    p.y.resize(static_cast<size_t>(n));
    p.z.resize(static_cast<size_t>(n));
    for (int64_t i = 0; i < n; ++i) {
        p.x[i] = xyz[3 * i];
        p.y[i] = xyz[3 * i + 1];
        p.z[i] = xyz[3 * i + 2];
    }
    return p;
}

void distance_row(const PointsSoA& p, int64_t i, float* out) {
    if (pair_kernels_have_avx2()) return distance_row_avx2(p, i, out);
    for (int64_t j = 0; j < p.size(); ++j) out[j] = pair_distance_scalar(p, i, j);
}

void compatibility_row(const PointsSoA& src, const PointsSoA& tgt, int64_t i, float sigma_d2,
                       float* out) {
    if (pair_kernels_have_avx2()) return compatibility_row_avx2(src, tgt, i, sigma_d2, out);
    for (int64_t j = 0; j < src.size(); ++j) {
        out[j] = pair_beta_scalar(pair_distance_scalar(src, i, j), pair_distance_scalar(tgt, i, j),
                                  sigma_d2);
    }
}

int64_t compatibility_row_sparse(const PointsSoA& src, const PointsSoA& tgt, int64_t i,
                                 float sigma_d2, RowScratch& scratch, std::vector<int32_t>& col,
                                 std::vector<float>& val) {
    const int64_t n = src.size();
    scratch.val.resize(static_cast<size_t>(n + 8));
    scratch.col.resize(static_cast<size_t>(n + 8));
    int64_t count = 0;
    if (pair_kernels_have_avx2()) {
        count = compatibility_row_sparse_avx2(src, tgt, i, sigma_d2, scratch.col.data(),
                                              scratch.val.data());
    } else {
        compatibility_row(src, tgt, i, sigma_d2, scratch.val.data());
        for (int64_t j = 0; j < n; ++j) {
            if (scratch.val[j] > 0.0f) {
                scratch.col[count] = static_cast<int32_t>(j);
                scratch.val[count] = scratch.val[j];
                ++count;
            }
        }
    }
    col.insert(col.end(), scratch.col.begin(), scratch.col.begin() + count);
    val.insert(val.end(), scratch.val.begin(), scratch.val.begin() + count);
    return count;
}

void residual_row(const float* px, const float* py, const float* pz, const PointsSoA& q,
                  float* out) {
    if (pair_kernels_have_avx2()) return residual_row_avx2(px, py, pz, q, out);
    for (int64_t j = 0; j < q.size(); ++j) {
        const float dx = px[j] - q.x[j], dy = py[j] - q.y[j], dz = pz[j] - q.z[j];
        out[j] = std::sqrt(dx * dx + dy * dy + dz * dz);
    }
}

bool is_local_max(const PointsSoA& p, const float* scores, int64_t i, float radius,
                  float* scratch) {
    const int64_t n = p.size();
    if (pair_kernels_have_avx2()) return !suppressed_avx2(p, scores, i, radius, 0, n);
    distance_row(p, i, scratch);
    for (int64_t j = 0; j < n; ++j) {
        if (scores[j] > scores[i] && scratch[j] < radius) return false;
    }
    return true;
}

}  // namespace gmf::models::kernels
