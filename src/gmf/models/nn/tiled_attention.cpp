// SPDX-License-Identifier: MIT
#include "gmf/models/nn/tiled_attention.hpp"

#include <ATen/Parallel.h>

#include <cmath>
#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/models/nn/sparse_attention_kernel.hpp"

namespace gmf::models {

namespace {

void check_tiled_attention_input(const torch::Tensor& t, const char* name,
                                 const CompatibilityGraph& graph) {
    if (t.dim() != 4 || t.size(0) != graph.batch_size() || t.size(3) != graph.num_nodes()) {
        throw InvalidArgument(
            std::string("tiled_compatibility_attention: ") + name +
            " must be [B, H, D, N] with B = " + std::to_string(graph.batch_size()) +
            " and N = " + std::to_string(graph.num_nodes()));
    }
    if (!t.device().is_cpu()) {
        throw InvalidArgument(std::string("tiled_compatibility_attention: ") + name + " is on " +
                              t.device().str() + "; the tiled form is CPU-only");
    }
    if (t.requires_grad() && torch::GradMode::is_enabled()) {
        throw InvalidArgument(std::string("tiled_compatibility_attention: ") + name +
                              " requires grad, but the tiled form has no backward (use the dense "
                              "form for training)");
    }
}

// [B, H, D, N] -> contiguous float32 [B, H, N, D]: the kernel gathers whole key rows.
torch::Tensor attention_rows_layout(const torch::Tensor& t) {
    return t.detach().to(torch::kFloat32).transpose(2, 3).contiguous();
}

}  // namespace

torch::Tensor tiled_compatibility_attention(const torch::Tensor& q, const torch::Tensor& k,
                                            const torch::Tensor& v,
                                            const CompatibilityGraph& graph) {
    check_tiled_attention_input(q, "q", graph);
    check_tiled_attention_input(k, "k", graph);
    check_tiled_attention_input(v, "v", graph);
    if (k.sizes() != q.sizes() || v.sizes() != q.sizes()) {
        throw InvalidArgument("tiled_compatibility_attention: q, k and v must have one shape");
    }
    const int64_t batch = q.size(0), heads = q.size(1), d = q.size(2), n = q.size(3);
    const torch::Tensor qt = attention_rows_layout(q);
    const torch::Tensor kt = attention_rows_layout(k);
    const torch::Tensor vt = attention_rows_layout(v);
    // Σ_j v_j over all N keys in float64 (the kernel's β = 0 term), [B, H, D].
    const torch::Tensor v_sum = vt.sum(2, /*keepdim=*/false, torch::kFloat64).to(torch::kFloat32);
    torch::Tensor out = torch::empty({batch, heads, n, d}, qt.options());
    // As the dense form: q·k / √D with √D from a double, in float32.
    const auto scale = static_cast<float>(std::sqrt(static_cast<double>(d)));

    struct Job {
        int64_t b, h;
        const CompatibilityTile* tile;
    };
    std::vector<Job> sparse_jobs;
    std::vector<Job> dense_jobs;
    for (int64_t b = 0; b < batch; ++b) {
        for (const CompatibilityTile& t : graph.tiles(b)) {
            for (int64_t h = 0; h < heads; ++h)
                (t.dense ? dense_jobs : sparse_jobs).push_back({b, h, &t});
        }
    }

    const float* qp = qt.data_ptr<float>();
    const float* kp = kt.data_ptr<float>();
    const float* vp = vt.data_ptr<float>();
    const float* sp = v_sum.data_ptr<float>();
    float* op = out.data_ptr<float>();
    const int64_t key_block = graph.tiling().key_block;
    const auto num_sparse = static_cast<int64_t>(sparse_jobs.size());
#pragma omp parallel num_threads(at::get_num_threads())
    {
        kernels::SparseAttentionScratch scratch;
#pragma omp for schedule(dynamic, 1)
        for (int64_t j = 0; j < num_sparse; ++j) {
            const Job& job = sparse_jobs[static_cast<size_t>(j)];
            const CompatibilityTile& t = *job.tile;
            const int64_t set = (job.b * heads + job.h) * n * d;
            kernels::KeyValues kv;
            kv.k = kp + set;
            kv.v = vp + set;
            kv.v_sum = sp + (job.b * heads + job.h) * d;
            kv.n = n;
            kv.d = d;
            kernels::SparseRows rows;
            rows.num_rows = t.end - t.begin;
            rows.row_ptr = t.row_ptr.data();
            rows.col = t.col.data();
            rows.val = t.val.data();
            kernels::sparse_attention_rows(qp + set + t.begin * d, kv, rows, scale, key_block,
                                           op + set + t.begin * d, scratch);
        }
    }

    // Dense tiles: the reference's operations on [rows, N] (the GEMMs parallelise themselves).
    for (const Job& job : dense_jobs) {
        const CompatibilityTile& t = *job.tile;
        const int64_t rows = t.end - t.begin;
        const torch::Tensor beta = graph.dense_rows(job.b, t.begin, t.end);
        const torch::Tensor qr = qt[job.b][job.h].narrow(0, t.begin, rows);
        const torch::Tensor logits =
            qr.matmul(kt[job.b][job.h].t()) / std::sqrt(static_cast<double>(d));
        const torch::Tensor weight = torch::softmax(beta * logits, -1);
        out[job.b][job.h].narrow(0, t.begin, rows).copy_(weight.matmul(vt[job.b][job.h]));
    }
    return out.transpose(2, 3);
}

}  // namespace gmf::models
