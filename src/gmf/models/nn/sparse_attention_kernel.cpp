// SPDX-License-Identifier: MIT
#include "gmf/models/nn/sparse_attention_kernel.hpp"

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace gmf::models::kernels {

namespace {

constexpr float kAttentionNegInf = -std::numeric_limits<float>::infinity();

// Scalar forms: any CPU and any width d.
struct AttentionOpsScalar {
    // out[e] = val[e] · (q·k_col[e] / scale); returns the max of out (−inf when cnt = 0).
    static float logits(const float* q, const float* k, int64_t d, const int32_t* col,
                        const float* val, int64_t cnt, float scale, float* out) {
        float m = kAttentionNegInf;
        for (int64_t e = 0; e < cnt; ++e) {
            const float* kr = k + static_cast<int64_t>(col[e]) * d;
            float s = 0;
            for (int64_t c = 0; c < d; ++c) s += q[c] * kr[c];
            out[e] = val[e] * (s / scale);
            m = std::max(m, out[e]);
        }
        return m;
    }
    // w[e] := exp(w[e] − m) − c; returns Σ exp(w[e] − m).
    static double exp_weights(float* w, int64_t cnt, float m, float c) {
        double z = 0;
        for (int64_t e = 0; e < cnt; ++e) {
            const float x = std::exp(w[e] - m);
            z += x;
            w[e] = x - c;
        }
        return z;
    }
    // acc += Σ_e w[e] · v_col[e].
    static void accumulate(float* acc, const float* v, int64_t d, const int32_t* col,
                           const float* w, int64_t cnt) {
        for (int64_t e = 0; e < cnt; ++e) {
            const float* vr = v + static_cast<int64_t>(col[e]) * d;
            for (int64_t c = 0; c < d; ++c) acc[c] += w[e] * vr[c];
        }
    }
};

// AVX2 + FMA forms for d a multiple of 8.
__attribute__((target("avx2,fma"))) inline float attention_hmax4(__m128 x) {
    x = _mm_max_ps(x, _mm_movehl_ps(x, x));
    x = _mm_max_ss(x, _mm_shuffle_ps(x, x, 1));
    return _mm_cvtss_f32(x);
}

__attribute__((target("avx2,fma"))) inline float attention_hsum8(__m256 x) {
    __m128 s = _mm_add_ps(_mm256_castps256_ps128(x), _mm256_extractf128_ps(x, 1));
    s = _mm_add_ps(s, _mm_movehl_ps(s, s));
    s = _mm_add_ss(s, _mm_shuffle_ps(s, s, 1));
    return _mm_cvtss_f32(s);
}

// exp(x) for x ≤ 0, ~2 ulp: Cody–Waite reduction x = n ln2 + r, |r| ≤ ln2/2, a degree-7
// polynomial for e^r (the Cephes expf coefficients), then 2^n by the exponent bits. x below
// −87.3 (e^x under the smallest normal float) gives 0.
__attribute__((target("avx2,fma"))) inline __m256 attention_exp8(__m256 x) {
    const __m256 lowest = _mm256_set1_ps(-87.3365f);
    const __m256 underflow = _mm256_cmp_ps(x, lowest, _CMP_LT_OQ);
    x = _mm256_max_ps(x, lowest);
    const __m256 n = _mm256_round_ps(_mm256_mul_ps(x, _mm256_set1_ps(1.44269504088896341f)),
                                     _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
    __m256 r = _mm256_fnmadd_ps(n, _mm256_set1_ps(0.693359375f), x);
    r = _mm256_fnmadd_ps(n, _mm256_set1_ps(-2.12194440e-4f), r);
    __m256 y = _mm256_set1_ps(1.9875691500e-4f);
    y = _mm256_fmadd_ps(y, r, _mm256_set1_ps(1.3981999507e-3f));
    y = _mm256_fmadd_ps(y, r, _mm256_set1_ps(8.3334519073e-3f));
    y = _mm256_fmadd_ps(y, r, _mm256_set1_ps(4.1665795894e-2f));
    y = _mm256_fmadd_ps(y, r, _mm256_set1_ps(1.6666665459e-1f));
    y = _mm256_fmadd_ps(y, r, _mm256_set1_ps(5.0000001201e-1f));
    y = _mm256_fmadd_ps(y, _mm256_mul_ps(r, r), _mm256_add_ps(r, _mm256_set1_ps(1.0f)));
    const __m256i e =
        _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127)), 23);
    return _mm256_andnot_ps(underflow, _mm256_mul_ps(y, _mm256_castsi256_ps(e)));
}

struct AttentionOpsAvx2 {
    __attribute__((target("avx2,fma"))) static float logits(const float* q, const float* k,
                                                            int64_t d, const int32_t* col,
                                                            const float* val, int64_t cnt,
                                                            float scale, float* out) {
        __m128 mv = _mm_set1_ps(kAttentionNegInf);
        const __m128 sv = _mm_set1_ps(scale);
        int64_t e = 0;
        // Four keys at a time share each load of q; two accumulators per key hide FMA latency.
        for (; e + 4 <= cnt; e += 4) {
            const float* k0 = k + static_cast<int64_t>(col[e]) * d;
            const float* k1 = k + static_cast<int64_t>(col[e + 1]) * d;
            const float* k2 = k + static_cast<int64_t>(col[e + 2]) * d;
            const float* k3 = k + static_cast<int64_t>(col[e + 3]) * d;
            __m256 a0 = _mm256_setzero_ps(), a1 = a0, a2 = a0, a3 = a0;
            __m256 b0 = a0, b1 = a0, b2 = a0, b3 = a0;
            int64_t c = 0;
            for (; c + 16 <= d; c += 16) {
                const __m256 qa = _mm256_loadu_ps(q + c);
                const __m256 qb = _mm256_loadu_ps(q + c + 8);
                a0 = _mm256_fmadd_ps(qa, _mm256_loadu_ps(k0 + c), a0);
                a1 = _mm256_fmadd_ps(qa, _mm256_loadu_ps(k1 + c), a1);
                a2 = _mm256_fmadd_ps(qa, _mm256_loadu_ps(k2 + c), a2);
                a3 = _mm256_fmadd_ps(qa, _mm256_loadu_ps(k3 + c), a3);
                b0 = _mm256_fmadd_ps(qb, _mm256_loadu_ps(k0 + c + 8), b0);
                b1 = _mm256_fmadd_ps(qb, _mm256_loadu_ps(k1 + c + 8), b1);
                b2 = _mm256_fmadd_ps(qb, _mm256_loadu_ps(k2 + c + 8), b2);
                b3 = _mm256_fmadd_ps(qb, _mm256_loadu_ps(k3 + c + 8), b3);
            }
            for (; c < d; c += 8) {
                const __m256 qa = _mm256_loadu_ps(q + c);
                a0 = _mm256_fmadd_ps(qa, _mm256_loadu_ps(k0 + c), a0);
                a1 = _mm256_fmadd_ps(qa, _mm256_loadu_ps(k1 + c), a1);
                a2 = _mm256_fmadd_ps(qa, _mm256_loadu_ps(k2 + c), a2);
                a3 = _mm256_fmadd_ps(qa, _mm256_loadu_ps(k3 + c), a3);
            }
            a0 = _mm256_add_ps(a0, b0);
            a1 = _mm256_add_ps(a1, b1);
            a2 = _mm256_add_ps(a2, b2);
            a3 = _mm256_add_ps(a3, b3);
            // hadd twice leaves [Σa0, Σa1, Σa2, Σa3] split across the two 128-bit halves.
            const __m256 h = _mm256_hadd_ps(_mm256_hadd_ps(a0, a1), _mm256_hadd_ps(a2, a3));
            const __m128 dots = _mm_add_ps(_mm256_castps256_ps128(h), _mm256_extractf128_ps(h, 1));
            const __m128 l = _mm_mul_ps(_mm_loadu_ps(val + e), _mm_div_ps(dots, sv));
            _mm_storeu_ps(out + e, l);
            mv = _mm_max_ps(mv, l);
        }
        float m = attention_hmax4(mv);
        for (; e < cnt; ++e) {
            const float* kr = k + static_cast<int64_t>(col[e]) * d;
            __m256 a = _mm256_setzero_ps();
            for (int64_t c = 0; c < d; c += 8) {
                a = _mm256_fmadd_ps(_mm256_loadu_ps(q + c), _mm256_loadu_ps(kr + c), a);
            }
            out[e] = val[e] * (attention_hsum8(a) / scale);
            m = std::max(m, out[e]);
        }
        return m;
    }

    __attribute__((target("avx2,fma"))) static double exp_weights(float* w, int64_t cnt, float m,
                                                                  float c) {
        const __m256 mv = _mm256_set1_ps(m);
        const __m256 cv = _mm256_set1_ps(c);
        __m256 z = _mm256_setzero_ps();
        int64_t e = 0;
        for (; e + 8 <= cnt; e += 8) {
            const __m256 x = attention_exp8(_mm256_sub_ps(_mm256_loadu_ps(w + e), mv));
            z = _mm256_add_ps(z, x);
            _mm256_storeu_ps(w + e, _mm256_sub_ps(x, cv));
        }
        double total = attention_hsum8(z);
        if (e < cnt) {  // the tail through a padded vector
            alignas(32) float tail[8];
            const int64_t left = cnt - e;
            for (int64_t i = 0; i < 8; ++i) tail[i] = i < left ? w[e + i] - m : -100.0f;
            const __m256 x = attention_exp8(_mm256_load_ps(tail));
            _mm256_store_ps(tail, x);
            for (int64_t i = 0; i < left; ++i) {
                total += tail[i];
                w[e + i] = tail[i] - c;
            }
        }
        return total;
    }

    __attribute__((target("avx2,fma"))) static void accumulate(float* acc, const float* v,
                                                               int64_t d, const int32_t* col,
                                                               const float* w, int64_t cnt) {
        int64_t c0 = 0;
        // 64 channels (8 registers) of the accumulator stay in registers over all entries.
        for (; c0 + 64 <= d; c0 += 64) {
            __m256 r0 = _mm256_loadu_ps(acc + c0), r1 = _mm256_loadu_ps(acc + c0 + 8);
            __m256 r2 = _mm256_loadu_ps(acc + c0 + 16), r3 = _mm256_loadu_ps(acc + c0 + 24);
            __m256 r4 = _mm256_loadu_ps(acc + c0 + 32), r5 = _mm256_loadu_ps(acc + c0 + 40);
            __m256 r6 = _mm256_loadu_ps(acc + c0 + 48), r7 = _mm256_loadu_ps(acc + c0 + 56);
            for (int64_t e = 0; e < cnt; ++e) {
                const float* vr = v + static_cast<int64_t>(col[e]) * d + c0;
                const __m256 we = _mm256_broadcast_ss(w + e);
                r0 = _mm256_fmadd_ps(we, _mm256_loadu_ps(vr), r0);
                r1 = _mm256_fmadd_ps(we, _mm256_loadu_ps(vr + 8), r1);
                r2 = _mm256_fmadd_ps(we, _mm256_loadu_ps(vr + 16), r2);
                r3 = _mm256_fmadd_ps(we, _mm256_loadu_ps(vr + 24), r3);
                r4 = _mm256_fmadd_ps(we, _mm256_loadu_ps(vr + 32), r4);
                r5 = _mm256_fmadd_ps(we, _mm256_loadu_ps(vr + 40), r5);
                r6 = _mm256_fmadd_ps(we, _mm256_loadu_ps(vr + 48), r6);
                r7 = _mm256_fmadd_ps(we, _mm256_loadu_ps(vr + 56), r7);
            }
            _mm256_storeu_ps(acc + c0, r0);
            _mm256_storeu_ps(acc + c0 + 8, r1);
            _mm256_storeu_ps(acc + c0 + 16, r2);
            _mm256_storeu_ps(acc + c0 + 24, r3);
            _mm256_storeu_ps(acc + c0 + 32, r4);
            _mm256_storeu_ps(acc + c0 + 40, r5);
            _mm256_storeu_ps(acc + c0 + 48, r6);
            _mm256_storeu_ps(acc + c0 + 56, r7);
        }
        for (; c0 < d; c0 += 8) {
            __m256 r0 = _mm256_loadu_ps(acc + c0);
            for (int64_t e = 0; e < cnt; ++e) {
                const float* vr = v + static_cast<int64_t>(col[e]) * d + c0;
                r0 = _mm256_fmadd_ps(_mm256_broadcast_ss(w + e), _mm256_loadu_ps(vr), r0);
            }
            _mm256_storeu_ps(acc + c0, r0);
        }
    }
};

// AVX-512F forms for d a multiple of 16 (twice the AVX2 width; 32 registers hold a 128-channel
// accumulator whole).
__attribute__((target("avx512f"))) inline __m512 attention_exp16(__m512 x) {
    const __m512 lowest = _mm512_set1_ps(-87.3365f);
    const __mmask16 keep = _mm512_cmp_ps_mask(x, lowest, _CMP_GE_OQ);
    x = _mm512_max_ps(x, lowest);
    const __m512 n = _mm512_roundscale_ps(_mm512_mul_ps(x, _mm512_set1_ps(1.44269504088896341f)),
                                          _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
    __m512 r = _mm512_fnmadd_ps(n, _mm512_set1_ps(0.693359375f), x);
    r = _mm512_fnmadd_ps(n, _mm512_set1_ps(-2.12194440e-4f), r);
    __m512 y = _mm512_set1_ps(1.9875691500e-4f);
    y = _mm512_fmadd_ps(y, r, _mm512_set1_ps(1.3981999507e-3f));
    y = _mm512_fmadd_ps(y, r, _mm512_set1_ps(8.3334519073e-3f));
    y = _mm512_fmadd_ps(y, r, _mm512_set1_ps(4.1665795894e-2f));
    y = _mm512_fmadd_ps(y, r, _mm512_set1_ps(1.6666665459e-1f));
    y = _mm512_fmadd_ps(y, r, _mm512_set1_ps(5.0000001201e-1f));
    y = _mm512_fmadd_ps(y, _mm512_mul_ps(r, r), _mm512_add_ps(r, _mm512_set1_ps(1.0f)));
    const __m512i e =
        _mm512_slli_epi32(_mm512_add_epi32(_mm512_cvtps_epi32(n), _mm512_set1_epi32(127)), 23);
    return _mm512_maskz_mov_ps(keep, _mm512_mul_ps(y, _mm512_castsi512_ps(e)));
}

// The two 8-lane halves of v, added.
__attribute__((target("avx512f"))) inline __m256 attention_fold16(__m512 v) {
    return _mm256_add_ps(_mm512_castps512_ps256(v),
                         _mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(v), 1)));
}

// [Σa, Σb, Σc, Σd] of four 16-lane vectors.
__attribute__((target("avx512f"))) inline __m128 attention_hsum4x16(__m512 a, __m512 b, __m512 c,
                                                                    __m512 d) {
    const __m256 h = _mm256_hadd_ps(_mm256_hadd_ps(attention_fold16(a), attention_fold16(b)),
                                    _mm256_hadd_ps(attention_fold16(c), attention_fold16(d)));
    return _mm_add_ps(_mm256_castps256_ps128(h), _mm256_extractf128_ps(h, 1));
}

struct AttentionOpsAvx512 {
    __attribute__((target("avx512f"))) static float logits(const float* q, const float* k,
                                                           int64_t d, const int32_t* col,
                                                           const float* val, int64_t cnt,
                                                           float scale, float* out) {
        __m128 mv = _mm_set1_ps(kAttentionNegInf);
        const __m128 sv = _mm_set1_ps(scale);
        int64_t e = 0;
        for (; e + 4 <= cnt; e += 4) {
            const float* k0 = k + static_cast<int64_t>(col[e]) * d;
            const float* k1 = k + static_cast<int64_t>(col[e + 1]) * d;
            const float* k2 = k + static_cast<int64_t>(col[e + 2]) * d;
            const float* k3 = k + static_cast<int64_t>(col[e + 3]) * d;
            __m512 a0 = _mm512_setzero_ps(), a1 = a0, a2 = a0, a3 = a0;
            __m512 b0 = a0, b1 = a0, b2 = a0, b3 = a0;
            int64_t c = 0;
            for (; c + 32 <= d; c += 32) {
                const __m512 qa = _mm512_loadu_ps(q + c);
                const __m512 qb = _mm512_loadu_ps(q + c + 16);
                a0 = _mm512_fmadd_ps(qa, _mm512_loadu_ps(k0 + c), a0);
                a1 = _mm512_fmadd_ps(qa, _mm512_loadu_ps(k1 + c), a1);
                a2 = _mm512_fmadd_ps(qa, _mm512_loadu_ps(k2 + c), a2);
                a3 = _mm512_fmadd_ps(qa, _mm512_loadu_ps(k3 + c), a3);
                b0 = _mm512_fmadd_ps(qb, _mm512_loadu_ps(k0 + c + 16), b0);
                b1 = _mm512_fmadd_ps(qb, _mm512_loadu_ps(k1 + c + 16), b1);
                b2 = _mm512_fmadd_ps(qb, _mm512_loadu_ps(k2 + c + 16), b2);
                b3 = _mm512_fmadd_ps(qb, _mm512_loadu_ps(k3 + c + 16), b3);
            }
            for (; c < d; c += 16) {
                const __m512 qa = _mm512_loadu_ps(q + c);
                a0 = _mm512_fmadd_ps(qa, _mm512_loadu_ps(k0 + c), a0);
                a1 = _mm512_fmadd_ps(qa, _mm512_loadu_ps(k1 + c), a1);
                a2 = _mm512_fmadd_ps(qa, _mm512_loadu_ps(k2 + c), a2);
                a3 = _mm512_fmadd_ps(qa, _mm512_loadu_ps(k3 + c), a3);
            }
            const __m128 dots = attention_hsum4x16(_mm512_add_ps(a0, b0), _mm512_add_ps(a1, b1),
                                                   _mm512_add_ps(a2, b2), _mm512_add_ps(a3, b3));
            const __m128 l = _mm_mul_ps(_mm_loadu_ps(val + e), _mm_div_ps(dots, sv));
            _mm_storeu_ps(out + e, l);
            mv = _mm_max_ps(mv, l);
        }
        alignas(16) float m4[4];
        _mm_store_ps(m4, mv);
        float m = std::max(std::max(m4[0], m4[1]), std::max(m4[2], m4[3]));
        for (; e < cnt; ++e) {
            const float* kr = k + static_cast<int64_t>(col[e]) * d;
            __m512 a = _mm512_setzero_ps();
            for (int64_t c = 0; c < d; c += 16) {
                a = _mm512_fmadd_ps(_mm512_loadu_ps(q + c), _mm512_loadu_ps(kr + c), a);
            }
            out[e] = val[e] * (_mm512_reduce_add_ps(a) / scale);
            m = std::max(m, out[e]);
        }
        return m;
    }

    __attribute__((target("avx512f"))) static double exp_weights(float* w, int64_t cnt, float m,
                                                                 float c) {
        const __m512 mv = _mm512_set1_ps(m);
        const __m512 cv = _mm512_set1_ps(c);
        __m512 z = _mm512_setzero_ps();
        int64_t e = 0;
        for (; e + 16 <= cnt; e += 16) {
            const __m512 x = attention_exp16(_mm512_sub_ps(_mm512_loadu_ps(w + e), mv));
            z = _mm512_add_ps(z, x);
            _mm512_storeu_ps(w + e, _mm512_sub_ps(x, cv));
        }
        if (e < cnt) {  // the tail under a mask
            const auto tail = static_cast<__mmask16>((1u << (cnt - e)) - 1);
            const __m512 x = _mm512_maskz_mov_ps(
                tail, attention_exp16(_mm512_sub_ps(_mm512_maskz_loadu_ps(tail, w + e), mv)));
            z = _mm512_add_ps(z, x);
            _mm512_mask_storeu_ps(w + e, tail, _mm512_sub_ps(x, cv));
        }
        return _mm512_reduce_add_ps(z);
    }

    __attribute__((target("avx512f"))) static void accumulate(float* acc, const float* v, int64_t d,
                                                              const int32_t* col, const float* w,
                                                              int64_t cnt) {
        int64_t c0 = 0;
        // 128 channels (8 registers) of the accumulator stay in registers over all entries.
        for (; c0 + 128 <= d; c0 += 128) {
            __m512 r[8];
            for (int i = 0; i < 8; ++i) r[i] = _mm512_loadu_ps(acc + c0 + 16 * i);
            for (int64_t e = 0; e < cnt; ++e) {
                const float* vr = v + static_cast<int64_t>(col[e]) * d + c0;
                const __m512 we = _mm512_set1_ps(w[e]);
                for (int i = 0; i < 8; ++i) {
                    r[i] = _mm512_fmadd_ps(we, _mm512_loadu_ps(vr + 16 * i), r[i]);
                }
            }
            for (int i = 0; i < 8; ++i) _mm512_storeu_ps(acc + c0 + 16 * i, r[i]);
        }
        for (; c0 < d; c0 += 16) {
            __m512 r0 = _mm512_loadu_ps(acc + c0);
            for (int64_t e = 0; e < cnt; ++e) {
                const float* vr = v + static_cast<int64_t>(col[e]) * d + c0;
                r0 = _mm512_fmadd_ps(_mm512_set1_ps(w[e]), _mm512_loadu_ps(vr), r0);
            }
            _mm512_storeu_ps(acc + c0, r0);
        }
    }
};

bool attention_cpu_has_avx2_fma() {
    static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    return has;
}

bool attention_cpu_has_avx512f() {
    static const bool has = __builtin_cpu_supports("avx512f");
    return has;
}

// acc += Σ_{j ∈ [begin, end)} v_j (a gap of a dense row: consecutive keys).
void attention_add_key_range(float* acc, const float* v, int64_t d, int64_t begin, int64_t end) {
    for (int64_t j = begin; j < end; ++j) {
        const float* vr = v + j * d;
        for (int64_t c = 0; c < d; ++c) acc[c] += vr[c];
    }
}

// The end of row r's entries below key `limit`, from its cursor (entries ascend by key).
inline int64_t attention_segment_end(const SparseRows& rows, int64_t r, int64_t from,
                                     int64_t limit) {
    const int64_t end = rows.row_ptr[r + 1];
    while (from < end && rows.col[from] < limit) ++from;
    return from;
}

template <class Ops>
void sparse_attention_rows_impl(const float* q, const KeyValues& kv, const SparseRows& rows,
                                float scale, int64_t key_block, float* out,
                                SparseAttentionScratch& s, const SparseAttentionStats* stats) {
    const int64_t R = rows.num_rows;
    const int64_t n = kv.n;
    const int64_t d = kv.d;
    const int64_t base = rows.row_ptr[0];
    s.weights.resize(static_cast<size_t>(rows.row_ptr[R] - base));
    s.acc.assign(static_cast<size_t>(R * d), 0.0f);
    s.row_max.assign(static_cast<size_t>(R), kAttentionNegInf);
    s.row_z.assign(static_cast<size_t>(R), 0.0f);
    s.cursor.resize(static_cast<size_t>(R));
    float* w = s.weights.data();
    const int64_t block = std::max<int64_t>(key_block, 1);

    // Pass 1: logits of the stored entries, key block by key block; running row maxima.
    for (int64_t r = 0; r < R; ++r) s.cursor[r] = rows.row_ptr[r];
    for (int64_t kb = 0; kb < n; kb += block) {
        const int64_t limit = std::min(n, kb + block);
        for (int64_t r = 0; r < R; ++r) {
            const int64_t p = s.cursor[r];
            const int64_t stop = attention_segment_end(rows, r, p, limit);
            if (stop > p) {
                const float m = Ops::logits(q + r * d, kv.k, d, rows.col + p, rows.val + p,
                                            stop - p, scale, w + (p - base));
                s.row_max[r] = std::max(s.row_max[r], m);
            }
            s.cursor[r] = stop;
        }
    }

    // Softmax terms per row (header): m, c, Z, and the accumulator's start value.
    for (int64_t r = 0; r < R; ++r) {
        const int64_t p0 = rows.row_ptr[r];
        const int64_t stored = rows.row_ptr[r + 1] - p0;
        const int64_t missing = n - stored;
        float m = s.row_max[r];
        float c = 0.0f;
        if (missing > 0) {
            m = std::max(m, 0.0f);
            c = std::exp(-m);
        }
        const bool dense_row = missing < n - missing;
        float* wr = w + (p0 - base);
        double z;
        if (stats && stats->weights) {
            // e_oj before the − c of a sparse row; x − c below rounds as the vector form does.
            z = Ops::exp_weights(wr, stored, m, 0.0f);
            std::copy(wr, wr + stored, stats->weights + (p0 - base));
            if (!dense_row) {
                for (int64_t e = 0; e < stored; ++e) wr[e] -= c;
            }
        } else {
            z = Ops::exp_weights(wr, stored, m, dense_row ? 0.0f : c);
        }
        z += static_cast<double>(c) * static_cast<double>(missing);
        s.row_z[r] = static_cast<float>(z);
        if (stats) {
            if (stats->row_max) stats->row_max[r] = m;
            if (stats->row_z) stats->row_z[r] = s.row_z[r];
            if (stats->row_c) stats->row_c[r] = c;
        }
        float* acc = s.acc.data() + r * d;
        if (missing == 0) continue;
        if (dense_row) {
            int64_t next = 0;  // first key not yet accounted for
            for (int64_t p = p0; p < p0 + stored; ++p) {
                attention_add_key_range(acc, kv.v, d, next, rows.col[p]);
                next = rows.col[p] + 1;
            }
            attention_add_key_range(acc, kv.v, d, next, n);
            for (int64_t ch = 0; ch < d; ++ch) acc[ch] *= c;
        } else {
            for (int64_t ch = 0; ch < d; ++ch) acc[ch] = c * kv.v_sum[ch];
        }
    }

    // Pass 2: Σ weights · v over the stored entries, key block by key block.
    for (int64_t r = 0; r < R; ++r) s.cursor[r] = rows.row_ptr[r];
    for (int64_t kb = 0; kb < n; kb += block) {
        const int64_t limit = std::min(n, kb + block);
        for (int64_t r = 0; r < R; ++r) {
            const int64_t p = s.cursor[r];
            const int64_t stop = attention_segment_end(rows, r, p, limit);
            if (stop > p) {
                Ops::accumulate(s.acc.data() + r * d, kv.v, d, rows.col + p, w + (p - base),
                                stop - p);
            }
            s.cursor[r] = stop;
        }
    }

    for (int64_t r = 0; r < R; ++r) {
        const float z = s.row_z[r];
        const float* acc = s.acc.data() + r * d;
        for (int64_t ch = 0; ch < d; ++ch) out[r * d + ch] = acc[ch] / z;
    }
}

}  // namespace

SparseAttentionIsa sparse_attention_best_isa(int64_t d) {
    if (attention_cpu_has_avx512f() && d % 16 == 0) return SparseAttentionIsa::kAvx512;
    if (attention_cpu_has_avx2_fma() && d % 8 == 0) return SparseAttentionIsa::kAvx2;
    return SparseAttentionIsa::kScalar;
}

bool sparse_attention_supported(SparseAttentionIsa isa, int64_t d) {
    switch (isa) {
        case SparseAttentionIsa::kBest:
        case SparseAttentionIsa::kScalar:
            return true;
        case SparseAttentionIsa::kAvx2:
            return attention_cpu_has_avx2_fma() && d % 8 == 0;
        case SparseAttentionIsa::kAvx512:
            return attention_cpu_has_avx512f() && d % 16 == 0;
    }
    return false;
}

void sparse_attention_rows(const float* q, const KeyValues& kv, const SparseRows& rows, float scale,
                           int64_t key_block, float* out, SparseAttentionScratch& scratch,
                           SparseAttentionIsa isa, const SparseAttentionStats* stats) {
    if (rows.num_rows <= 0) return;
    if (isa == SparseAttentionIsa::kBest || !sparse_attention_supported(isa, kv.d)) {
        isa = sparse_attention_best_isa(kv.d);
    }
    switch (isa) {
        case SparseAttentionIsa::kAvx512:
            return sparse_attention_rows_impl<AttentionOpsAvx512>(q, kv, rows, scale, key_block,
                                                                  out, scratch, stats);
        case SparseAttentionIsa::kAvx2:
            return sparse_attention_rows_impl<AttentionOpsAvx2>(q, kv, rows, scale, key_block, out,
                                                                scratch, stats);
        default:
            return sparse_attention_rows_impl<AttentionOpsScalar>(q, kv, rows, scale, key_block,
                                                                  out, scratch, stats);
    }
}

}  // namespace gmf::models::kernels
