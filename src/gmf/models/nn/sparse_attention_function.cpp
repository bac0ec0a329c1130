// SPDX-License-Identifier: MIT
#include "gmf/models/nn/sparse_attention_function.hpp"

#include <ATen/Parallel.h>
#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/models/nn/sparse_attention_kernel.hpp"

namespace gmf::models {

namespace {

using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// ---------------------------------------------------------------------------------------------
// Row kernels of the backward. D-wide rows of Q, K, V, G are gathered by index; the weights are
// per entry. Scalar forms for any d, AVX-512F forms for d % 16 == 0.

struct BackwardOpsScalar {
    static float dot(const float* a, const float* b, int64_t d) {
        float s = 0;
        for (int64_t c = 0; c < d; ++c) s += a[c] * b[c];
        return s;
    }
    // out[e] = x · rows[idx[e]]
    static void dots(const float* x, const float* rows, int64_t d, const int32_t* idx, int64_t cnt,
                     float* out) {
        for (int64_t e = 0; e < cnt; ++e) out[e] = dot(x, rows + int64_t{idx[e]} * d, d);
    }
    // acc += Σ_e w[e] rows[idx[e]]
    static void accumulate(float* acc, const float* rows, int64_t d, const int32_t* idx,
                           const float* w, int64_t cnt) {
        for (int64_t e = 0; e < cnt; ++e) {
            const float* r = rows + int64_t{idx[e]} * d;
            for (int64_t c = 0; c < d; ++c) acc[c] += w[e] * r[c];
        }
    }
    // acc += Σ_{o ∈ [begin, end)} w[o] rows[o]
    static void accumulate_range(float* acc, const float* rows, int64_t d, int64_t begin,
                                 int64_t end, const float* w) {
        for (int64_t o = begin; o < end; ++o) {
            const float* r = rows + o * d;
            for (int64_t c = 0; c < d; ++c) acc[c] += w[o] * r[c];
        }
    }
};

struct BackwardOpsAvx512 {
    __attribute__((target("avx512f"))) static float dot(const float* a, const float* b,
                                                        int64_t d) {
        __m512 s0 = _mm512_setzero_ps(), s1 = s0;
        int64_t c = 0;
        for (; c + 32 <= d; c += 32) {
            s0 = _mm512_fmadd_ps(_mm512_loadu_ps(a + c), _mm512_loadu_ps(b + c), s0);
            s1 = _mm512_fmadd_ps(_mm512_loadu_ps(a + c + 16), _mm512_loadu_ps(b + c + 16), s1);
        }
        for (; c < d; c += 16) {
            s0 = _mm512_fmadd_ps(_mm512_loadu_ps(a + c), _mm512_loadu_ps(b + c), s0);
        }
        return _mm512_reduce_add_ps(_mm512_add_ps(s0, s1));
    }

    __attribute__((target("avx512f"))) static void dots(const float* x, const float* rows,
                                                        int64_t d, const int32_t* idx,
                                                        int64_t cnt, float* out) {
        if (d != 128) {
            for (int64_t e = 0; e < cnt; ++e) out[e] = dot(x, rows + int64_t{idx[e]} * d, d);
            return;
        }
        // PointDSC's width: x stays in 8 registers over all entries.
        __m512 xr[8];
        for (int i = 0; i < 8; ++i) xr[i] = _mm512_loadu_ps(x + 16 * i);
        for (int64_t e = 0; e < cnt; ++e) {
            const float* r = rows + int64_t{idx[e]} * 128;
            __m512 s0 = _mm512_mul_ps(xr[0], _mm512_loadu_ps(r));
            __m512 s1 = _mm512_mul_ps(xr[1], _mm512_loadu_ps(r + 16));
            s0 = _mm512_fmadd_ps(xr[2], _mm512_loadu_ps(r + 32), s0);
            s1 = _mm512_fmadd_ps(xr[3], _mm512_loadu_ps(r + 48), s1);
            s0 = _mm512_fmadd_ps(xr[4], _mm512_loadu_ps(r + 64), s0);
            s1 = _mm512_fmadd_ps(xr[5], _mm512_loadu_ps(r + 80), s1);
            s0 = _mm512_fmadd_ps(xr[6], _mm512_loadu_ps(r + 96), s0);
            s1 = _mm512_fmadd_ps(xr[7], _mm512_loadu_ps(r + 112), s1);
            out[e] = _mm512_reduce_add_ps(_mm512_add_ps(s0, s1));
        }
    }

    __attribute__((target("avx512f"))) static void accumulate(float* acc, const float* rows,
                                                              int64_t d, const int32_t* idx,
                                                              const float* w, int64_t cnt) {
        int64_t c0 = 0;
        // 128 channels of the accumulator stay in registers over all entries.
        for (; c0 + 128 <= d; c0 += 128) {
            __m512 r[8];
            for (int i = 0; i < 8; ++i) r[i] = _mm512_loadu_ps(acc + c0 + 16 * i);
            for (int64_t e = 0; e < cnt; ++e) {
                const float* x = rows + int64_t{idx[e]} * d + c0;
                const __m512 we = _mm512_set1_ps(w[e]);
                for (int i = 0; i < 8; ++i) r[i] = _mm512_fmadd_ps(we, _mm512_loadu_ps(x + 16 * i), r[i]);
            }
            for (int i = 0; i < 8; ++i) _mm512_storeu_ps(acc + c0 + 16 * i, r[i]);
        }
        for (; c0 < d; c0 += 16) {
            __m512 r0 = _mm512_loadu_ps(acc + c0);
            for (int64_t e = 0; e < cnt; ++e) {
                const float* x = rows + int64_t{idx[e]} * d + c0;
                r0 = _mm512_fmadd_ps(_mm512_set1_ps(w[e]), _mm512_loadu_ps(x), r0);
            }
            _mm512_storeu_ps(acc + c0, r0);
        }
    }

    __attribute__((target("avx512f"))) static void accumulate_range(float* acc, const float* rows,
                                                                    int64_t d, int64_t begin,
                                                                    int64_t end, const float* w) {
        for (int64_t c0 = 0; c0 < d; c0 += 16) {
            __m512 r0 = _mm512_loadu_ps(acc + c0);
            for (int64_t o = begin; o < end; ++o) {
                r0 = _mm512_fmadd_ps(_mm512_set1_ps(w[o]), _mm512_loadu_ps(rows + o * d + c0), r0);
            }
            _mm512_storeu_ps(acc + c0, r0);
        }
    }
};

bool backward_has_avx512(int64_t d) {
    static const bool has = __builtin_cpu_supports("avx512f");
    return has && d % 16 == 0;
}

// One (set, head) of the backward: its rows in row layout [n, d].
struct BackwardSet {
    int64_t n = 0, d = 0;
    float inv_scale = 1;
    const float *q = nullptr, *k = nullptr, *v = nullptr, *g = nullptr, *msg = nullptr;
    const float *row_z = nullptr, *row_a = nullptr;  // Z_o, a_o = c_o / Z_o
    const float* r = nullptr;                        // R = Σ_o a_o g_o, [d]
    const int64_t* row_ptr = nullptr;                // [n + 1], global entry offsets
    const int32_t* col = nullptr;
    const float* val = nullptr;
    const int64_t* col_ptr = nullptr;  // [n + 1]
    const int32_t* col_row = nullptr;
    const int64_t* col_pos = nullptr;
    const float* e = nullptr;  // e_oj per global entry (this head)
    float* ds = nullptr;       // ∂L/∂s_oj / √D per global entry (this head), written by pass A
    float* p = nullptr;        // p_oj per global entry (this head), written by pass A
    float *dq = nullptr, *dk = nullptr, *dv = nullptr;
};

// Pass A, query rows [begin, end): ∂L/∂s over each row's entries, and dq.
template <class Ops>
void backward_rows(const BackwardSet& s, int64_t begin, int64_t end, std::vector<float>& buf) {
    const int64_t d = s.d;
    for (int64_t o = begin; o < end; ++o) {
        const int64_t p0 = s.row_ptr[o];
        const int64_t cnt = s.row_ptr[o + 1] - p0;
        float* dq = s.dq + o * d;
        std::fill(dq, dq + d, 0.0f);
        if (cnt == 0) continue;
        const float* g = s.g + o * d;
        const float gm = Ops::dot(g, s.msg + o * d, d);
        const float z = s.row_z[o];
        buf.resize(static_cast<size_t>(cnt));
        Ops::dots(g, s.v, d, s.col + p0, cnt, buf.data());
        for (int64_t e = 0; e < cnt; ++e) {
            const float pw = s.e[p0 + e] / z;
            s.p[p0 + e] = pw;
            const float ds = s.val[p0 + e] * (pw * (buf[e] - gm)) * s.inv_scale;
            s.ds[p0 + e] = ds;
            buf[e] = ds;
        }
        Ops::accumulate(dq, s.k, d, s.col + p0, buf.data(), cnt);
    }
}

// Pass B, keys [begin, end): dk and dv over each column's entries.
template <class Ops>
void backward_columns(const BackwardSet& s, int64_t begin, int64_t end, std::vector<float>& wk,
                      std::vector<float>& wv) {
    const int64_t d = s.d;
    const int64_t n = s.n;
    for (int64_t j = begin; j < end; ++j) {
        const int64_t x0 = s.col_ptr[j];
        const int64_t cnt = s.col_ptr[j + 1] - x0;
        const int64_t missing = n - cnt;
        const bool dense_column = missing < n - missing;
        float* dk = s.dk + j * d;
        float* dv = s.dv + j * d;
        std::fill(dk, dk + d, 0.0f);
        if (dense_column || missing == 0) {
            std::fill(dv, dv + d, 0.0f);
        } else {
            std::copy(s.r, s.r + d, dv);
        }
        if (cnt > 0) {
            wk.resize(static_cast<size_t>(cnt));
            wv.resize(static_cast<size_t>(cnt));
            const int32_t* rows = s.col_row + x0;
            for (int64_t x = 0; x < cnt; ++x) {
                const int64_t pos = s.col_pos[x0 + x];
                wk[x] = s.ds[pos];
                wv[x] = dense_column ? s.p[pos] : s.p[pos] - s.row_a[rows[x]];
            }
            Ops::accumulate(dk, s.q, d, rows, wk.data(), cnt);
            Ops::accumulate(dv, s.g, d, rows, wv.data(), cnt);
        }
        if (dense_column && missing > 0) {
            // Σ_{o : j ∉ S_o} a_o g_o directly over the gaps of the column: no cancellation.
            int64_t next = 0;
            for (int64_t x = 0; x < cnt; ++x) {
                const int64_t o = s.col_row[x0 + x];
                Ops::accumulate_range(dv, s.g, d, next, o, s.row_a);
                next = o + 1;
            }
            Ops::accumulate_range(dv, s.g, d, next, n, s.row_a);
        }
    }
}

void check_attention_input(const torch::Tensor& t, const char* name,
                           const SparseCompatibility& pattern) {
    if (t.dim() != 4 || t.size(0) != pattern.batch_size || t.size(3) != pattern.num_nodes) {
        throw InvalidArgument(std::string("sparse_compatibility_attention: ") + name +
                              " must be [B, H, D, N] with B = " +
                              std::to_string(pattern.batch_size) +
                              " and N = " + std::to_string(pattern.num_nodes));
    }
    if (!t.device().is_cpu() || t.scalar_type() != torch::kFloat32) {
        throw InvalidArgument(std::string("sparse_compatibility_attention: ") + name +
                              " must be float32 on the CPU (the dense form takes the others)");
    }
}

// [B, H, D, N] -> contiguous [B, H, N, D]: the kernels gather whole rows.
torch::Tensor rows_layout(const torch::Tensor& t) { return t.transpose(2, 3).contiguous(); }

struct RowJob {
    int64_t b, h, begin, end;
};

std::vector<RowJob> row_jobs(int64_t batch, int64_t heads, int64_t n, int64_t block) {
    std::vector<RowJob> jobs;
    for (int64_t b = 0; b < batch; ++b) {
        for (int64_t h = 0; h < heads; ++h) {
            for (int64_t r = 0; r < n; r += block) jobs.push_back({b, h, r, std::min(n, r + block)});
        }
    }
    return jobs;
}

class SparseAttentionFunction : public torch::autograd::Function<SparseAttentionFunction> {
   public:
    static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& q,
                                 const torch::Tensor& k, const torch::Tensor& v,
                                 const SparseCompatibility& pattern,
                                 const SparseAttentionOptions& options) {
        const int64_t batch = q.size(0), heads = q.size(1), d = q.size(2), n = q.size(3);
        const int64_t nnz = pattern.nonzeros();
        const torch::Tensor qt = rows_layout(q);
        const torch::Tensor kt = rows_layout(k);
        const torch::Tensor vt = rows_layout(v);
        // Σ_j v_j over all N keys in float64 (the β = 0 term), as the tiled form.
        const torch::Tensor v_sum = vt.sum(2, false, torch::kFloat64).to(torch::kFloat32);
        torch::Tensor out = torch::empty({batch, heads, n, d}, qt.options());
        torch::Tensor row_m = torch::empty({batch, heads, n}, qt.options());
        torch::Tensor row_z = torch::empty_like(row_m);
        torch::Tensor row_c = torch::empty_like(row_m);
        torch::Tensor weights = torch::empty({heads, nnz}, qt.options());
        // As the dense form: q·k / √D with √D from a double, in float32.
        const auto scale = static_cast<float>(std::sqrt(static_cast<double>(d)));

        const std::vector<RowJob> jobs = row_jobs(batch, heads, n, options.row_block);
        const float *qp = qt.data_ptr<float>(), *kp = kt.data_ptr<float>(),
                    *vp = vt.data_ptr<float>(), *sp = v_sum.data_ptr<float>();
        float *op = out.data_ptr<float>(), *mp = row_m.data_ptr<float>(),
              *zp = row_z.data_ptr<float>(), *cp = row_c.data_ptr<float>(),
              *wp = weights.data_ptr<float>();
        const int64_t* rp = pattern.row_ptr.data_ptr<int64_t>();
        const int32_t* colp = pattern.col.data_ptr<int32_t>();
        const float* valp = pattern.val.data_ptr<float>();
        const auto num_jobs = static_cast<int64_t>(jobs.size());
#pragma omp parallel num_threads(at::get_num_threads())
        {
            kernels::SparseAttentionScratch scratch;
#pragma omp for schedule(dynamic, 1)
            for (int64_t i = 0; i < num_jobs; ++i) {
                const RowJob& job = jobs[static_cast<size_t>(i)];
                const int64_t set = job.b * heads + job.h;
                kernels::KeyValues kv;
                kv.k = kp + set * n * d;
                kv.v = vp + set * n * d;
                kv.v_sum = sp + set * d;
                kv.n = n;
                kv.d = d;
                kernels::SparseRows rows;
                rows.num_rows = job.end - job.begin;
                rows.row_ptr = rp + job.b * (n + 1) + job.begin;
                rows.col = colp;
                rows.val = valp;
                kernels::SparseAttentionStats stats;
                stats.row_max = mp + set * n + job.begin;
                stats.row_z = zp + set * n + job.begin;
                stats.row_c = cp + set * n + job.begin;
                stats.weights = wp + job.h * nnz + rows.row_ptr[0];
                kernels::sparse_attention_rows(qp + (set * n + job.begin) * d, kv, rows, scale,
                                               options.key_block, op + (set * n + job.begin) * d,
                                               scratch, kernels::SparseAttentionIsa::kBest, &stats);
            }
        }

        auto& saved = ctx->saved_data;
        saved["q"] = qt;
        saved["k"] = kt;
        saved["v"] = vt;
        saved["out"] = out;
        saved["row_z"] = row_z;
        saved["row_c"] = row_c;
        saved["weights"] = weights;
        saved["row_ptr"] = pattern.row_ptr;
        saved["col"] = pattern.col;
        saved["val"] = pattern.val;
        saved["col_ptr"] = pattern.col_ptr;
        saved["col_row"] = pattern.col_row;
        saved["col_pos"] = pattern.col_pos;
        saved["row_block"] = options.row_block;
        saved["scale"] = static_cast<double>(scale);
        return out.transpose(2, 3).contiguous();
    }

    // First order only: the gradients it returns have no graph of their own (PointDSC's losses
    // need no second derivative through the attention).
    static variable_list backward(AutogradContext* ctx, variable_list grads) {
        if (!grads[0].defined()) {  // the message did not reach the loss
            return {torch::Tensor(), torch::Tensor(), torch::Tensor(), torch::Tensor(),
                    torch::Tensor()};
        }
        auto& saved = ctx->saved_data;
        const torch::Tensor qt = saved["q"].toTensor(), kt = saved["k"].toTensor(),
                            vt = saved["v"].toTensor(), out = saved["out"].toTensor();
        const torch::Tensor row_z = saved["row_z"].toTensor(), row_c = saved["row_c"].toTensor();
        const torch::Tensor weights = saved["weights"].toTensor();
        const torch::Tensor row_ptr = saved["row_ptr"].toTensor(), col = saved["col"].toTensor(),
                            val = saved["val"].toTensor(), col_ptr = saved["col_ptr"].toTensor(),
                            col_row = saved["col_row"].toTensor(),
                            col_pos = saved["col_pos"].toTensor();
        const int64_t row_block = saved["row_block"].toInt();
        const auto scale = static_cast<float>(saved["scale"].toDouble());
        const int64_t batch = qt.size(0), heads = qt.size(1), n = qt.size(2), d = qt.size(3);
        const int64_t nnz = col.numel();

        const torch::Tensor g = rows_layout(grads[0].to(torch::kFloat32));
        // a_o = c_o / Z_o: the weight of every β = 0 key of row o; R = Σ_o a_o g_o (float64).
        const torch::Tensor row_a = row_c / row_z;
        const torch::Tensor r =
            (row_a.unsqueeze(-1).to(torch::kFloat64) * g).sum(2).to(torch::kFloat32);
        torch::Tensor dq = torch::empty_like(qt), dk = torch::empty_like(qt),
                      dv = torch::empty_like(qt);
        torch::Tensor ds = torch::empty({heads, nnz}, qt.options());
        torch::Tensor pw = torch::empty({heads, nnz}, qt.options());

        const bool avx512 = backward_has_avx512(d);
        auto set_of = [&](int64_t b, int64_t h) {
            const int64_t set = b * heads + h;
            BackwardSet s;
            s.n = n;
            s.d = d;
            s.inv_scale = 1.0f / scale;
            s.q = qt.data_ptr<float>() + set * n * d;
            s.k = kt.data_ptr<float>() + set * n * d;
            s.v = vt.data_ptr<float>() + set * n * d;
            s.g = g.data_ptr<float>() + set * n * d;
            s.msg = out.data_ptr<float>() + set * n * d;
            s.row_z = row_z.data_ptr<float>() + set * n;
            s.row_a = row_a.data_ptr<float>() + set * n;
            s.r = r.data_ptr<float>() + set * d;
            s.row_ptr = row_ptr.data_ptr<int64_t>() + b * (n + 1);
            s.col = col.data_ptr<int32_t>();
            s.val = val.data_ptr<float>();
            s.col_ptr = col_ptr.data_ptr<int64_t>() + b * (n + 1);
            s.col_row = col_row.data_ptr<int32_t>();
            s.col_pos = col_pos.data_ptr<int64_t>();
            s.e = weights.data_ptr<float>() + h * nnz;
            s.ds = ds.data_ptr<float>() + h * nnz;
            s.p = pw.data_ptr<float>() + h * nnz;
            s.dq = dq.data_ptr<float>() + set * n * d;
            s.dk = dk.data_ptr<float>() + set * n * d;
            s.dv = dv.data_ptr<float>() + set * n * d;
            return s;
        };
        const std::vector<RowJob> jobs = row_jobs(batch, heads, n, row_block);
        const auto num_jobs = static_cast<int64_t>(jobs.size());
        // Pass B reads what pass A wrote for every row of a set, hence two parallel loops.
#pragma omp parallel num_threads(at::get_num_threads())
        {
            std::vector<float> buf, wk, wv;
#pragma omp for schedule(dynamic, 1)
            for (int64_t i = 0; i < num_jobs; ++i) {
                const RowJob& job = jobs[static_cast<size_t>(i)];
                const BackwardSet s = set_of(job.b, job.h);
                if (avx512) {
                    backward_rows<BackwardOpsAvx512>(s, job.begin, job.end, buf);
                } else {
                    backward_rows<BackwardOpsScalar>(s, job.begin, job.end, buf);
                }
            }
#pragma omp for schedule(dynamic, 1)
            for (int64_t i = 0; i < num_jobs; ++i) {
                const RowJob& job = jobs[static_cast<size_t>(i)];
                const BackwardSet s = set_of(job.b, job.h);
                if (avx512) {
                    backward_columns<BackwardOpsAvx512>(s, job.begin, job.end, wk, wv);
                } else {
                    backward_columns<BackwardOpsScalar>(s, job.begin, job.end, wk, wv);
                }
            }
        }
        return {dq.transpose(2, 3), dk.transpose(2, 3), dv.transpose(2, 3), torch::Tensor(),
                torch::Tensor()};
    }
};

}  // namespace

void SparseAttentionOptions::validate() const {
    if (row_block < 1) {
        throw InvalidArgument("SparseAttentionOptions.row_block = " + std::to_string(row_block) +
                              ": must be >= 1");
    }
    if (key_block < 1) {
        throw InvalidArgument("SparseAttentionOptions.key_block = " + std::to_string(key_block) +
                              ": must be >= 1");
    }
}

torch::Tensor sparse_compatibility_attention(const torch::Tensor& q, const torch::Tensor& k,
                                             const torch::Tensor& v,
                                             const SparseCompatibility& pattern,
                                             const SparseAttentionOptions& options) {
    options.validate();
    if (!pattern.defined()) {
        throw InvalidArgument("sparse_compatibility_attention: the pattern is empty");
    }
    check_attention_input(q, "q", pattern);
    check_attention_input(k, "k", pattern);
    check_attention_input(v, "v", pattern);
    if (k.sizes() != q.sizes() || v.sizes() != q.sizes()) {
        throw InvalidArgument("sparse_compatibility_attention: q, k and v must have one shape");
    }
    return SparseAttentionFunction::apply(q, k, v, pattern, options);
}

}  // namespace gmf::models
