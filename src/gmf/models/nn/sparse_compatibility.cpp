// SPDX-License-Identifier: MIT
#include "gmf/models/nn/sparse_compatibility.hpp"

#include <ATen/Parallel.h>

#include <algorithm>
#include <limits>
#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/models/nn/pair_kernels.hpp"

namespace gmf::models {

namespace {

// col_ptr / col_row / col_pos from row_ptr / col: a counting sort per set, in parallel over sets;
// rows ascend within each column.
void build_transpose(SparseCompatibility& s) {
    const int64_t batch = s.batch_size, n = s.num_nodes;
    const int64_t total = s.nonzeros();
    const int64_t* rp = s.row_ptr.data_ptr<int64_t>();
    const int32_t* colp = s.col.data_ptr<int32_t>();
    s.col_ptr = torch::empty({batch, n + 1}, torch::kInt64);
    s.col_row = torch::empty({total}, torch::kInt32);
    s.col_pos = torch::empty({total}, torch::kInt64);
    int64_t* cp = s.col_ptr.data_ptr<int64_t>();
    int32_t* crow = s.col_row.data_ptr<int32_t>();
    int64_t* cpos = s.col_pos.data_ptr<int64_t>();
    at::parallel_for(0, batch, 1, [&](int64_t lo, int64_t hi) {
        std::vector<int64_t> cursor(static_cast<size_t>(n));
        for (int64_t b = lo; b < hi; ++b) {
            const int64_t* r = rp + b * (n + 1);
            int64_t* c = cp + b * (n + 1);
            std::fill(c, c + n + 1, 0);
            for (int64_t p = r[0]; p < r[n]; ++p) ++c[colp[p] + 1];
            c[0] = r[0];
            for (int64_t j = 1; j <= n; ++j) c[j] += c[j - 1];
            std::copy(c, c + n, cursor.begin());
            for (int64_t i = 0; i < n; ++i) {
                for (int64_t p = r[i]; p < r[i + 1]; ++p) {
                    const int64_t x = cursor[static_cast<size_t>(colp[p])]++;
                    crow[x] = static_cast<int32_t>(i);
                    cpos[x] = p;
                }
            }
        }
    });
}

}  // namespace

SparseCompatibility SparseCompatibility::from_dense(const torch::Tensor& beta_in) {
    if (beta_in.dim() != 3 || beta_in.size(1) != beta_in.size(2)) {
        throw InvalidArgument("SparseCompatibility::from_dense: β must be [B, N, N]");
    }
    if (!beta_in.device().is_cpu()) {
        throw InvalidArgument("SparseCompatibility::from_dense: β is on " +
                              beta_in.device().str() + "; the sparse form is CPU-only");
    }
    const int64_t batch = beta_in.size(0);
    const int64_t n = beta_in.size(1);
    if (n > std::numeric_limits<int32_t>::max()) {
        throw InvalidArgument("SparseCompatibility::from_dense: N = " + std::to_string(n) +
                              " exceeds the int32 key index");
    }
    const torch::Tensor beta = beta_in.detach().to(torch::kFloat32).contiguous();
    const float* bp = beta.data_ptr<float>();
    SparseCompatibility s;
    s.batch_size = batch;
    s.num_nodes = n;
    s.row_ptr = torch::empty({batch, n + 1}, torch::kInt64);
    int64_t* rp = s.row_ptr.data_ptr<int64_t>();
    at::parallel_for(0, batch * n, 64, [&](int64_t lo, int64_t hi) {
        for (int64_t i = lo; i < hi; ++i) {
            const float* row = bp + i * n;
            int64_t cnt = 0;
            for (int64_t j = 0; j < n; ++j) cnt += row[j] > 0 ? 1 : 0;
            rp[(i / n) * (n + 1) + i % n + 1] = cnt;
        }
    });
    int64_t total = 0;
    for (int64_t b = 0; b < batch; ++b) {
        int64_t* r = rp + b * (n + 1);
        r[0] = total;
        for (int64_t i = 1; i <= n; ++i) r[i] += r[i - 1];
        total = r[n];
    }
    s.col = torch::empty({total}, torch::kInt32);
    s.val = torch::empty({total}, torch::kFloat32);
    int32_t* colp = s.col.data_ptr<int32_t>();
    float* valp = s.val.data_ptr<float>();
    at::parallel_for(0, batch * n, 64, [&](int64_t lo, int64_t hi) {
        for (int64_t i = lo; i < hi; ++i) {
            const float* row = bp + i * n;
            int64_t p = rp[(i / n) * (n + 1) + i % n];
            for (int64_t j = 0; j < n; ++j) {
                if (row[j] > 0) {
                    colp[p] = static_cast<int32_t>(j);
                    valp[p] = row[j];
                    ++p;
                }
            }
        }
    });
    build_transpose(s);
    return s;
}

SparseCompatibility SparseCompatibility::from_points(const torch::Tensor& src,
                                                     const torch::Tensor& tgt,
                                                     const torch::Tensor& sigma_d) {
    if (src.dim() != 3 || src.size(2) != 3 || src.sizes() != tgt.sizes()) {
        throw InvalidArgument("SparseCompatibility::from_points: src and tgt must be [B, N, 3]");
    }
    if (!src.device().is_cpu() || !tgt.device().is_cpu()) {
        throw InvalidArgument("SparseCompatibility::from_points: points on " +
                              src.device().str() + "; the sparse form is CPU-only");
    }
    if (src.size(1) > std::numeric_limits<int32_t>::max()) {
        throw InvalidArgument("SparseCompatibility::from_points: N = " +
                              std::to_string(src.size(1)) + " exceeds the int32 key index");
    }
    const int64_t batch = src.size(0), n = src.size(1);
    // σ_d² rounded in float32, as sigma_d.pow(2) in spatial_compatibility.
    const float sigma = sigma_d.detach().cpu().to(torch::kFloat32).item<float>();
    const float sigma_d2 = sigma * sigma;
    const torch::Tensor s32 = src.detach().to(torch::kFloat32).contiguous();
    const torch::Tensor t32 = tgt.detach().to(torch::kFloat32).contiguous();
    std::vector<kernels::PointsSoA> ps, pt;
    for (int64_t b = 0; b < batch; ++b) {
        ps.push_back(kernels::to_soa(s32.data_ptr<float>() + b * n * 3, n));
        pt.push_back(kernels::to_soa(t32.data_ptr<float>() + b * n * 3, n));
    }
    // Rows in blocks, each block's entries into its own buffers, then one copy at the offsets.
    constexpr int64_t kBlock = 32;
    const int64_t blocks_per_set = (n + kBlock - 1) / kBlock;
    const int64_t num_blocks = batch * blocks_per_set;
    std::vector<std::vector<int32_t>> cols(static_cast<size_t>(num_blocks));
    std::vector<std::vector<float>> vals(static_cast<size_t>(num_blocks));
    SparseCompatibility s;
    s.batch_size = batch;
    s.num_nodes = n;
    s.row_ptr = torch::empty({batch, n + 1}, torch::kInt64);
    int64_t* rp = s.row_ptr.data_ptr<int64_t>();
#pragma omp parallel num_threads(at::get_num_threads())
    {
        kernels::RowScratch scratch;
#pragma omp for schedule(dynamic, 1)
        for (int64_t blk = 0; blk < num_blocks; ++blk) {
            const int64_t b = blk / blocks_per_set;
            const int64_t begin = (blk % blocks_per_set) * kBlock;
            const int64_t end = std::min(n, begin + kBlock);
            auto& c = cols[static_cast<size_t>(blk)];
            auto& v = vals[static_cast<size_t>(blk)];
            for (int64_t i = begin; i < end; ++i) {
                rp[b * (n + 1) + i + 1] = kernels::compatibility_row_sparse(
                    ps[static_cast<size_t>(b)], pt[static_cast<size_t>(b)], i, sigma_d2, scratch,
                    c, v);
            }
        }
    }
    int64_t total = 0;
    std::vector<int64_t> block_start(static_cast<size_t>(num_blocks));
    for (int64_t b = 0; b < batch; ++b) {
        int64_t* r = rp + b * (n + 1);
        r[0] = total;
        for (int64_t i = 1; i <= n; ++i) r[i] += r[i - 1];
        total = r[n];
        for (int64_t k = 0; k < blocks_per_set; ++k) {
            block_start[static_cast<size_t>(b * blocks_per_set + k)] = r[k * kBlock];
        }
    }
    s.col = torch::empty({total}, torch::kInt32);
    s.val = torch::empty({total}, torch::kFloat32);
    int32_t* colp = s.col.data_ptr<int32_t>();
    float* valp = s.val.data_ptr<float>();
    at::parallel_for(0, num_blocks, 8, [&](int64_t lo, int64_t hi) {
        for (int64_t blk = lo; blk < hi; ++blk) {
            const auto& c = cols[static_cast<size_t>(blk)];
            const auto& v = vals[static_cast<size_t>(blk)];
            const int64_t at = block_start[static_cast<size_t>(blk)];
            std::copy(c.begin(), c.end(), colp + at);
            std::copy(v.begin(), v.end(), valp + at);
        }
    });
    build_transpose(s);
    return s;
}

double SparseCompatibility::density() const {
    const double cells = static_cast<double>(batch_size) * static_cast<double>(num_nodes) *
                         static_cast<double>(num_nodes);
    return cells > 0 ? static_cast<double>(nonzeros()) / cells : 0.0;
}

}  // namespace gmf::models
