// SPDX-License-Identifier: MIT
#include "gmf/models/gmf/morton_order.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

#include "gmf/core/error.hpp"

namespace gmf::models {

namespace {

constexpr int kMortonBits = 21;

// Bits 0..20 of v spread to positions 0, 3, 6, ... (the classic magic-number split).
std::uint64_t morton_spread(std::uint32_t v) {
    std::uint64_t x = v & 0x1fffffULL;
    x = (x | x << 32) & 0x1f00000000ffffULL;
    x = (x | x << 16) & 0x1f0000ff0000ffULL;
    x = (x | x << 8) & 0x100f00f00f00f00fULL;
    x = (x | x << 4) & 0x10c30c30c30c30c3ULL;
    x = (x | x << 2) & 0x1249249249249249ULL;
    return x;
}

// Codes of one set's points [N, 3] (float64, CPU, contiguous) in its bounding box.
std::vector<std::uint64_t> morton_codes(const double* p, int64_t n) {
    double lo[3], hi[3];
    for (int d = 0; d < 3; ++d) {
        lo[d] = hi[d] = n ? p[d] : 0.0;
    }
    for (int64_t i = 0; i < n; ++i) {
        for (int d = 0; d < 3; ++d) {
            lo[d] = std::min(lo[d], p[3 * i + d]);
            hi[d] = std::max(hi[d], p[3 * i + d]);
        }
    }
    const double cells = static_cast<double>((1u << kMortonBits) - 1);
    std::vector<std::uint64_t> codes(static_cast<size_t>(n));
    for (int64_t i = 0; i < n; ++i) {
        std::uint32_t q[3];
        for (int d = 0; d < 3; ++d) {
            const double extent = hi[d] - lo[d];
            const double f = extent > 0 ? (p[3 * i + d] - lo[d]) / extent : 0.0;
            q[d] = static_cast<std::uint32_t>(std::lround(std::clamp(f, 0.0, 1.0) * cells));
        }
        codes[static_cast<size_t>(i)] = morton_code(q[0], q[1], q[2]);
    }
    return codes;
}

torch::Tensor morton_points(const torch::Tensor& t, const char* name) {
    if (!t.defined() || t.dim() != 3 || t.size(2) != 3) {
        throw InvalidArgument(std::string("morton_order: ") + name + " must be [B, N, 3]");
    }
    return t.detach().to(torch::kCPU, torch::kFloat64).contiguous();
}

}  // namespace

std::uint64_t morton_code(std::uint32_t x, std::uint32_t y, std::uint32_t z) {
    return morton_spread(x) | morton_spread(y) << 1 | morton_spread(z) << 2;
}

MortonOrder morton_order(const torch::Tensor& src, const torch::Tensor& tgt) {
    const torch::Tensor s = morton_points(src, "src");
    const torch::Tensor q = morton_points(tgt, "tgt");
    if (s.sizes() != q.sizes()) throw InvalidArgument("morton_order: src and tgt differ in shape");
    const int64_t b = s.size(0), n = s.size(1);
    torch::Tensor order = torch::empty({b, n}, torch::kInt64);
    torch::Tensor inverse = torch::empty({b, n}, torch::kInt64);
    for (int64_t k = 0; k < b; ++k) {
        const auto cs = morton_codes(s.data_ptr<double>() + k * n * 3, n);
        const auto ct = morton_codes(q.data_ptr<double>() + k * n * 3, n);
        std::vector<int64_t> idx(static_cast<size_t>(n));
        std::iota(idx.begin(), idx.end(), 0);
        std::sort(idx.begin(), idx.end(), [&](int64_t a, int64_t c) {
            const auto ua = static_cast<size_t>(a), uc = static_cast<size_t>(c);
            if (cs[ua] != cs[uc]) return cs[ua] < cs[uc];
            if (ct[ua] != ct[uc]) return ct[ua] < ct[uc];
            return a < c;
        });
        int64_t* o = order.data_ptr<int64_t>() + k * n;
        int64_t* inv = inverse.data_ptr<int64_t>() + k * n;
        for (int64_t r = 0; r < n; ++r) {
            o[r] = idx[static_cast<size_t>(r)];
            inv[idx[static_cast<size_t>(r)]] = r;
        }
    }
    return {order.to(src.device()), inverse.to(src.device())};
}

torch::Tensor permute_tokens(const torch::Tensor& t, const torch::Tensor& order) {
    return t.gather(1, order.unsqueeze(-1).expand({order.size(0), order.size(1), t.size(2)}));
}

}  // namespace gmf::models
