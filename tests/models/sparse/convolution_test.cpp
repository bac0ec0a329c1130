// SPDX-License-Identifier: MIT
// The generalised sparse convolution against dense torch convolutions (issue 3 item 4): on a full
// grid and on random sparse subsets (inactive inputs = 0, compared at the active output sites),
// forward and gradients with respect to the input features and the kernel; strided and transposed
// forms; a 6-D brute-force reference (729 offsets); batch norm over active sites only.
#include <gtest/gtest.h>
#include <omp.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/models/sparse/convolution.hpp"
#include "gmf/models/sparse/coordinate_hash.hpp"
#include "gmf/models/sparse/coordinates.hpp"
#include "gmf/models/sparse/kernel_map.hpp"
#include "gmf/models/sparse/sparse_tensor.hpp"

namespace gmf::models::sparse::conv_test {
namespace {

using torch::indexing::Slice;

double max_abs_diff(const torch::Tensor& a, const torch::Tensor& b) {
    return (a.to(torch::kFloat64) - b.to(torch::kFloat64)).abs().max().item<double>();
}

// A dense kernel [C_out, C_in, k_0, ..., k_{D-1}] (convolution) or [C_in, C_out, k...]
// (transposed convolution) as the sparse [K, C_in, C_out] with axis 0 varying fastest.
torch::Tensor sparse_kernel_from_dense(const torch::Tensor& w, bool transposed) {
    const int64_t d = w.dim() - 2;
    std::vector<int64_t> perm;
    for (int64_t a = d - 1; a >= 0; --a) perm.push_back(2 + a);
    if (transposed) {
        perm.push_back(0);
        perm.push_back(1);
    } else {
        perm.push_back(1);
        perm.push_back(0);
    }
    const int64_t c_in = transposed ? w.size(0) : w.size(1);
    const int64_t c_out = transposed ? w.size(1) : w.size(0);
    return w.permute(perm).reshape({-1, c_in, c_out}).contiguous();
}

// Sites of a grid of `shape` with probability `density`, as rows [0, x_0, ..., x_{D-1}] scaled by
// `spacing` (raster order), at least one site.
CoordinateSet random_sites(const std::vector<int64_t>& shape, double density, uint32_t seed,
                           int64_t spacing = 1) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    CoordinateSet set;
    set.dimension = static_cast<int>(shape.size());
    set.tensor_stride.assign(shape.size(), spacing);
    int64_t total = 1;
    for (int64_t s : shape) total *= s;
    for (int64_t idx = 0; idx < total; ++idx) {
        if (u(rng) >= density && !(idx == total - 1 && set.coords.empty())) continue;
        set.coords.push_back(0);
        int64_t r = idx;
        std::vector<int32_t> x(shape.size());
        for (int64_t a = static_cast<int64_t>(shape.size()) - 1; a >= 0; --a) {
            x[static_cast<size_t>(a)] =
                static_cast<int32_t>((r % shape[static_cast<size_t>(a)]) * spacing);
            r /= shape[static_cast<size_t>(a)];
        }
        set.coords.insert(set.coords.end(), x.begin(), x.end());
    }
    return set;
}

// The dense-grid index tensors (one per axis) of a set's rows, coordinates divided by `unit`.
std::vector<torch::Tensor> grid_indices(const CoordinateSet& set, int64_t unit) {
    std::vector<torch::Tensor> idx;
    for (int d = 0; d < set.dimension; ++d) {
        std::vector<int64_t> v;
        for (int64_t i = 0; i < set.size(); ++i) v.push_back(set.row(i)[d + 1] / unit);
        idx.push_back(torch::tensor(v, torch::kInt64));
    }
    return idx;
}

// dense[0, :, sites] as [M, C].
torch::Tensor at_sites(const torch::Tensor& dense, const std::vector<torch::Tensor>& idx) {
    std::vector<torch::indexing::TensorIndex> index{0, Slice()};
    for (const auto& t : idx) index.emplace_back(t);
    return dense.index(index).t();
}

// A leaf dense input [1, C, shape...] that is zero except at the sites, where it holds `f`.
torch::Tensor dense_from_sites(const torch::Tensor& f, const std::vector<torch::Tensor>& idx,
                               const std::vector<int64_t>& shape) {
    std::vector<int64_t> size{1, f.size(1)};
    size.insert(size.end(), shape.begin(), shape.end());
    torch::Tensor dense = torch::zeros(size, f.options());
    std::vector<torch::indexing::TensorIndex> index{0, Slice()};
    for (const auto& t : idx) index.emplace_back(t);
    dense.index_put_(index, f.t());
    return dense.detach().requires_grad_(true);
}

torch::Tensor dense_conv(const torch::Tensor& x, const torch::Tensor& w, int64_t stride,
                         int64_t padding, int64_t dilation) {
    const int64_t d = x.dim() - 2;
    if (d == 1) return torch::conv1d(x, w, {}, stride, padding, dilation);
    if (d == 2) return torch::conv2d(x, w, {}, stride, padding, dilation);
    return torch::conv3d(x, w, {}, stride, padding, dilation);
}

struct ConvComparison {
    double forward = 0, grad_features = 0, grad_kernel = 0;
};

// One sparse convolution on `sites` (at tensor stride `spacing`) against the dense convolution of
// the same kernel, compared at the active output sites: forward values and the gradients of
// L = Σ_o <R_o, out_o>.
ConvComparison compare_with_dense(const std::vector<int64_t>& shape, double density,
                                  int64_t kernel_size, int64_t stride, int64_t dilation,
                                  torch::Dtype dtype, uint32_t seed) {
    torch::manual_seed(seed);
    const int64_t c_in = 3, c_out = 4;
    const auto d = static_cast<int64_t>(shape.size());
    auto manager = std::make_shared<CoordinateManager>(static_cast<int>(d));
    auto sites = manager->insert(random_sites(shape, density, seed));
    const auto opts = torch::TensorOptions().dtype(dtype);
    const torch::Tensor f = torch::rand({sites->size(), c_in}, opts) * 2 - 1;
    const SparseTensor x(f.clone().requires_grad_(true), sites, manager);

    SparseConvolution conv(
        SparseConvolutionOptions(c_in, c_out, kernel_size, d).stride(stride).dilation(dilation));
    conv->to(dtype);
    std::vector<int64_t> wshape{c_out, c_in};
    for (int64_t a = 0; a < d; ++a) wshape.push_back(kernel_size);
    const torch::Tensor w = (torch::rand(wshape, opts) - 0.5).requires_grad_(true);
    {
        torch::NoGradGuard no_grad;
        conv->kernel_stack().copy_(sparse_kernel_from_dense(w, false));
    }
    const SparseTensor y = conv->forward(x);

    // Odd kernels are centred: padding (k / 2)·dilation; even ones start at the site: padding 0.
    const int64_t padding = (kernel_size % 2 == 1) ? (kernel_size / 2) * dilation : 0;
    const auto in_idx = grid_indices(*sites, 1);
    // Zeros beyond the sites' grid, so that every output site has its full dense receptive field.
    std::vector<int64_t> dense_shape(shape);
    for (auto& s : dense_shape) s += (kernel_size - 1) * dilation;
    const torch::Tensor dense_in = dense_from_sites(f, in_idx, dense_shape);
    const torch::Tensor dense_out = dense_conv(dense_in, w, stride, padding, dilation);
    const auto out_idx = grid_indices(y.coordinate_set(), stride);
    const torch::Tensor dense_at = at_sites(dense_out, out_idx);

    const torch::Tensor r = torch::rand({y.size(), c_out}, opts);
    (y.features() * r).sum().backward();
    (dense_at * r).sum().backward();

    ConvComparison c;
    c.forward = max_abs_diff(y.features(), dense_at);
    c.grad_features = max_abs_diff(x.features().grad(), at_sites(dense_in.grad(), in_idx));
    c.grad_kernel = max_abs_diff(conv->kernel.grad().reshape_as(conv->kernel_stack()),
                                 sparse_kernel_from_dense(w.grad(), false));
    return c;
}

void expect_within(const ConvComparison& c, double tol) {
    EXPECT_LE(c.forward, tol);
    EXPECT_LE(c.grad_features, tol);
    EXPECT_LE(c.grad_kernel, tol);
    std::printf("      max |sparse - dense|: forward %.3g, dL/dF %.3g, dL/dW %.3g\n", c.forward,
                c.grad_features, c.grad_kernel);
}

TEST(SparseCoordinates, HashFindsEveryRowAndNothingElse) {
    for (const int32_t span : {5, 1 << 20}) {  // one packed word, then several
        std::mt19937 rng(7);
        std::uniform_int_distribution<int32_t> u(-span, span);
        std::vector<int32_t> rows;
        std::map<std::vector<int32_t>, int64_t> reference;
        std::vector<int64_t> expected_inverse;
        for (int i = 0; i < 3000; ++i) {
            std::vector<int32_t> r{u(rng) & 1};
            for (int d = 0; d < 6; ++d) r.push_back(u(rng));
            rows.insert(rows.end(), r.begin(), r.end());
            const auto it = reference.emplace(r, static_cast<int64_t>(reference.size())).first;
            expected_inverse.push_back(it->second);
        }
        const Quantization q = unique_rows(rows, 6);
        EXPECT_EQ(q.coordinates.size(), static_cast<int64_t>(reference.size()));
        EXPECT_EQ(q.inverse, expected_inverse);
        for (int64_t m = 0; m < q.coordinates.size(); ++m) {
            const int32_t* r = q.coordinates.row(m);
            EXPECT_EQ(reference.at(std::vector<int32_t>(r, r + 7)), m);
            // The first point of each voxel is the one kept.
            EXPECT_EQ(q.inverse[static_cast<size_t>(q.unique_index[static_cast<size_t>(m)])], m);
        }
    }
    // Packing: keys of distinct rows differ; key(c + δ) = key(c) + Δ inside the box.
    const KeyPacking packing({0, -(1 << 30), -(1 << 30)}, {1, 1 << 30, 1 << 30});
    EXPECT_EQ(packing.words(), 2);  // 1 + 32 + 32 bits
    const int32_t a[3] = {1, -5, 17}, b[3] = {1, -7, -(1 << 29)};
    const int64_t off[3] = {0, -2, -(1 << 29) - 17};
    uint64_t ka[2], kb[2], dk[2];
    packing.pack(a, ka);
    packing.pack(b, kb);
    packing.delta(off, dk);
    EXPECT_EQ(ka[0] + dk[0], kb[0]);
    EXPECT_EQ(ka[1] + dk[1], kb[1]);
}

TEST(SparseCoordinates, QuantizeFloorsNegativesAndKeepsTheFirstPoint) {
    const double pts[] = {0.01, -0.01, 0.049, -0.049, 0.051, 0.02, 0.02, -0.04};
    const int64_t batch[] = {0, 0, 0, 1};
    const Quantization q = quantize(pts, batch, 4, 2, 0.05);
    ASSERT_EQ(q.coordinates.size(), 3);
    EXPECT_EQ(std::vector<int32_t>(q.coordinates.row(0), q.coordinates.row(0) + 3),
              (std::vector<int32_t>{0, 0, -1}));
    EXPECT_EQ(std::vector<int32_t>(q.coordinates.row(1), q.coordinates.row(1) + 3),
              (std::vector<int32_t>{0, 1, 0}));
    // Point 3 shares point 0's voxel but not its batch.
    EXPECT_EQ(std::vector<int32_t>(q.coordinates.row(2), q.coordinates.row(2) + 3),
              (std::vector<int32_t>{1, 0, -1}));
    EXPECT_EQ(q.inverse, (std::vector<int64_t>{0, 0, 1, 2}));
    EXPECT_EQ(q.unique_index, (std::vector<int64_t>{0, 2, 3}));
    EXPECT_THROW(quantize(pts, batch, 4, 2, 0.0), InvalidArgument);

    // Feature rules on the torch side: average and first point.
    const torch::Tensor p = torch::from_blob(const_cast<double*>(pts), {4, 2}, torch::kFloat64);
    const torch::Tensor bt = torch::tensor({0, 0, 0, 1}, torch::kInt64);
    const torch::Tensor f = torch::tensor({{1.f}, {3.f}, {5.f}, {7.f}});
    const VoxelizedInput avg = voxelize(p, bt, f, 0.05, FeatureRule::kAverage);
    const VoxelizedInput first = voxelize(p, bt, f, 0.05, FeatureRule::kFirst);
    EXPECT_TRUE(torch::equal(avg.tensor.features(), torch::tensor({{2.f}, {5.f}, {7.f}})));
    EXPECT_TRUE(torch::equal(first.tensor.features(), torch::tensor({{1.f}, {5.f}, {7.f}})));
    EXPECT_TRUE(
        torch::equal(slice(avg.tensor, avg.inverse), torch::tensor({{2.f}, {2.f}, {5.f}, {7.f}})));
}

TEST(SparseCoordinates, KernelOffsetsFollowMinkowskiOrder) {
    const KernelRegion odd(2, 3);
    int64_t o[2];
    odd.offset(0, {2, 2}, o);
    EXPECT_EQ(o[0], -2);
    EXPECT_EQ(o[1], -2);
    odd.offset(1, {2, 2}, o);  // axis 0 varies fastest
    EXPECT_EQ(o[0], 0);
    EXPECT_EQ(o[1], -2);
    odd.offset(4, {1, 1}, o);
    EXPECT_EQ(o[0], 0);
    EXPECT_EQ(o[1], 0);
    const KernelRegion even(2, 2);
    even.offset(3, {4, 4}, o);
    EXPECT_EQ(o[0], 4);
    EXPECT_EQ(o[1], 4);
    EXPECT_EQ(KernelRegion(6, 3).volume(), 729);
}

// Large enough for the parallel paths (kernel-map search >= 2^20 probes, offset groups >= 2^25
// multiply-adds): 1 and 2 threads give bit-identical maps, outputs and gradients.
TEST(SparseCoordinates, KernelMapDoesNotDependOnTheThreadCount) {
    const CoordinateSet sites = random_sites({80, 80, 80}, 0.3, 3);
    const CoordinateSet coarse = strided(sites, {2, 2, 2});
    ASSERT_GE(coarse.size() * 27, int64_t{1} << 20);
    const int before = omp_get_max_threads();
    omp_set_num_threads(1);
    const KernelMap one = kernel_map(sites, coarse, KernelRegion(3, 3));
    omp_set_num_threads(2);
    const KernelMap two = kernel_map(sites, coarse, KernelRegion(3, 3));
    omp_set_num_threads(before);
    EXPECT_GT(one.num_pairs(), sites.size());
    EXPECT_EQ(one.begin, two.begin);
    EXPECT_EQ(one.in, two.in);
    EXPECT_EQ(one.out, two.out);
}

TEST(SparseConv, ResultDoesNotDependOnTheThreadCount) {
    torch::manual_seed(13);
    auto manager = std::make_shared<CoordinateManager>(3);
    auto sites = manager->insert(random_sites({24, 24, 24}, 0.5, 13));
    SparseConvolution conv(SparseConvolutionOptions(64, 64, 3, 3));
    const torch::Tensor f = torch::rand({sites->size(), 64});
    const torch::Tensor r = torch::rand({sites->size(), 64});
    const int before = at::get_num_threads();
    std::vector<torch::Tensor> results;
    for (const int threads : {1, 2}) {
        at::set_num_threads(threads);
        conv->zero_grad();
        const torch::Tensor x = f.clone().requires_grad_(true);
        const torch::Tensor y = conv->forward(SparseTensor(x, sites, manager)).features();
        (y * r).sum().backward();
        results.push_back(y.detach());
        results.push_back(x.grad());
        results.push_back(conv->kernel.grad().clone());
    }
    at::set_num_threads(before);
    const DeviceKernelMap& map =
        manager->kernel_map(*sites, *sites, KernelRegion(3, 3), false, torch::Device(torch::kCPU));
    ASSERT_GE(map.num_pairs() * 64 * 64, int64_t{1} << 25);
    for (int i = 0; i < 3; ++i) {
        EXPECT_TRUE(torch::equal(results[i], results[i + 3]))
            << i << ": max diff " << (results[i] - results[i + 3]).abs().max().item<double>();
    }
}

TEST(SparseConv, EqualsDenseConv2dOnAFullGrid) {
    expect_within(compare_with_dense({7, 6}, 1.0, 3, 1, 1, torch::kFloat32, 1), 1e-5);
}

TEST(SparseConv, EqualsDenseConv3dOnARandomSparseSubset) {
    expect_within(compare_with_dense({6, 7, 5}, 0.35, 3, 1, 1, torch::kFloat32, 2), 1e-5);
    expect_within(compare_with_dense({6, 7, 5}, 0.35, 3, 1, 1, torch::kFloat64, 2), 1e-12);
}

TEST(SparseConv, EqualsDenseConv1dWithDilationAndEvenKernels) {
    expect_within(compare_with_dense({40}, 0.5, 3, 1, 2, torch::kFloat32, 3), 1e-5);
    expect_within(compare_with_dense({40}, 0.5, 4, 1, 1, torch::kFloat32, 4), 1e-5);
}

TEST(SparseConv, StridedEqualsDenseStridedConv3d) {
    // Output sites floor(x / 2)·2 of the active inputs; dense output index j <-> coordinate 2j.
    expect_within(compare_with_dense({7, 6, 5}, 0.3, 3, 2, 1, torch::kFloat32, 5), 1e-5);
    expect_within(compare_with_dense({8, 6, 6}, 0.3, 2, 2, 1, torch::kFloat32, 6), 1e-5);
    expect_within(compare_with_dense({9, 9}, 0.4, 3, 3, 1, torch::kFloat32, 7), 1e-5);
}

TEST(SparseConv, TransposedEqualsDenseConvTranspose3dOnTheFinerSites) {
    torch::manual_seed(8);
    const std::vector<int64_t> shape{7, 6, 5};
    const int64_t c_in = 4, c_out = 3;
    auto manager = std::make_shared<CoordinateManager>(3);
    auto fine = manager->insert(random_sites(shape, 0.3, 8));
    auto coarse = manager->coarser(*fine, {2, 2, 2});
    const torch::Tensor f = torch::rand({coarse->size(), c_in}) * 2 - 1;
    const SparseTensor x(f.clone().requires_grad_(true), coarse, manager);
    SparseConvolution tr(SparseConvolutionOptions(c_in, c_out, 3, 3).stride(2).transposed(true));
    const torch::Tensor w = (torch::rand({c_in, c_out, 3, 3, 3}) - 0.5).requires_grad_(true);
    {
        torch::NoGradGuard no_grad;
        tr->kernel.copy_(sparse_kernel_from_dense(w, true));
    }
    const SparseTensor y = tr->forward(x);
    ASSERT_EQ(y.coordinate_set_ptr(), fine);  // back to the existing finer set

    std::vector<int64_t> coarse_shape, output_padding;
    for (int64_t s : shape) {
        coarse_shape.push_back((s + 1) / 2);
        output_padding.push_back(s - (2 * ((s + 1) / 2) - 1));
    }
    const auto coarse_idx = grid_indices(*coarse, 2);
    const torch::Tensor dense_in = dense_from_sites(f, coarse_idx, coarse_shape);
    const torch::Tensor dense_out = torch::conv_transpose3d(dense_in, w, {}, 2, 1, output_padding);
    const auto fine_idx = grid_indices(*fine, 1);
    const torch::Tensor dense_at = at_sites(dense_out, fine_idx);
    const torch::Tensor r = torch::rand({y.size(), c_out});
    (y.features() * r).sum().backward();
    (dense_at * r).sum().backward();
    ConvComparison c;
    c.forward = max_abs_diff(y.features(), dense_at);
    c.grad_features = max_abs_diff(x.features().grad(), at_sites(dense_in.grad(), coarse_idx));
    c.grad_kernel = max_abs_diff(tr->kernel.grad(), sparse_kernel_from_dense(w.grad(), true));
    expect_within(c, 1e-5);

    // Without a finer level there is nothing to return to.
    SparseConvolution up(SparseConvolutionOptions(c_in, c_out, 3, 3).stride(4).transposed(true));
    EXPECT_THROW(up->forward(SparseTensor(f, coarse, manager)), InvalidArgument);
}

// In 6-D (729 offsets) against a brute-force double loop over all site pairs, for strides 1, 2.
TEST(SparseConv, SixDimensionalEqualsBruteForce) {
    for (const int64_t stride : {1, 2}) {
        torch::manual_seed(9);
        auto manager = std::make_shared<CoordinateManager>(6);
        auto sites = manager->insert(random_sites({4, 3, 4, 3, 3, 4}, 0.12, 9));
        const int64_t c_in = 2, c_out = 3;
        const torch::Tensor f =
            (torch::rand({sites->size(), c_in}, torch::kFloat64) * 2 - 1).requires_grad_(true);
        SparseConvolution conv(SparseConvolutionOptions(c_in, c_out, 3, 6).stride(stride));
        conv->to(torch::kFloat64);
        const SparseTensor y = conv->forward(SparseTensor(f, sites, manager));
        const CoordinateSet& out = y.coordinate_set();

        std::vector<int64_t> pi, po, pk;
        for (int64_t o = 0; o < out.size(); ++o) {
            for (int64_t i = 0; i < sites->size(); ++i) {
                int64_t k = 0, scale = 1;
                bool inside = true;
                for (int d = 0; d < 6 && inside; ++d) {
                    const int64_t delta = sites->row(i)[d + 1] - out.row(o)[d + 1];
                    inside = delta >= -1 && delta <= 1;
                    k += (delta + 1) * scale;
                    scale *= 3;
                }
                if (inside) {
                    pi.push_back(i);
                    po.push_back(o);
                    pk.push_back(k);
                }
            }
        }
        const torch::Tensor ti = torch::tensor(pi), to = torch::tensor(po), tk = torch::tensor(pk);
        const torch::Tensor kernel = conv->kernel.detach().clone().requires_grad_(true);
        const torch::Tensor products =
            torch::bmm(f.index_select(0, ti).unsqueeze(1), kernel.index_select(0, tk)).squeeze(1);
        const torch::Tensor ref =
            torch::zeros({out.size(), c_out}, torch::kFloat64).index_add(0, to, products);
        ASSERT_GT(static_cast<int64_t>(pi.size()), 4 * sites->size());

        const torch::Tensor r = torch::rand({out.size(), c_out}, torch::kFloat64);
        const auto g = torch::autograd::grad({(y.features() * r).sum()}, {f, conv->kernel});
        const auto gr = torch::autograd::grad({(ref * r).sum()}, {f, kernel});
        ConvComparison c;
        c.forward = max_abs_diff(y.features(), ref);
        c.grad_features = max_abs_diff(g[0], gr[0]);
        c.grad_kernel = max_abs_diff(g[1], gr[1]);
        std::printf("      6-D stride %ld: %ld sites -> %ld, %zu pairs\n",
                    static_cast<long>(stride), static_cast<long>(sites->size()),
                    static_cast<long>(out.size()), pi.size());
        expect_within(c, 1e-12);
    }
}

TEST(SparseConv, KernelSizeOneIsAMatrixProductWithBias) {
    auto manager = std::make_shared<CoordinateManager>(3);
    auto sites = manager->insert(random_sites({4, 4, 4}, 0.5, 10));
    const torch::Tensor f = torch::rand({sites->size(), 5});
    SparseConvolution conv(SparseConvolutionOptions(5, 2, 1, 3).bias(true));
    EXPECT_EQ(conv->kernel.sizes(), (std::vector<int64_t>{5, 2}));  // ME's use_mm layout
    EXPECT_EQ(conv->bias.sizes(), (std::vector<int64_t>{1, 2}));
    const SparseTensor y = conv->forward(SparseTensor(f, sites, manager));
    EXPECT_LE(max_abs_diff(y.features(), f.mm(conv->kernel) + conv->bias), 1e-6);
    EXPECT_EQ(y.coordinate_set_ptr(), sites);
    // ME's init bound 1/sqrt(K · C_in).
    SparseConvolution big(SparseConvolutionOptions(8, 16, 3, 3));
    EXPECT_LE(big->kernel.abs().max().item<double>(), 1.0 / std::sqrt(27.0 * 8.0));
    EXPECT_GT(big->kernel.abs().max().item<double>(), 0.9 / std::sqrt(27.0 * 8.0));
}

TEST(SparseBatchNorm, UsesTheStatisticsOfTheActiveSitesOnly) {
    torch::manual_seed(11);
    const std::vector<int64_t> shape{6, 6, 6};
    auto manager = std::make_shared<CoordinateManager>(3);
    auto sites = manager->insert(random_sites(shape, 0.25, 11));
    const torch::Tensor f = torch::randn({sites->size(), 4}) * 3 + 2;
    SparseBatchNorm norm(SparseBatchNormOptions(4).momentum(0.05));
    norm->train();
    const torch::Tensor y = norm->forward(SparseTensor(f, sites, manager)).features();
    const torch::Tensor mean = f.mean(0);
    const torch::Tensor var = f.var(0, /*unbiased=*/false);
    EXPECT_LE(max_abs_diff(y, (f - mean) / torch::sqrt(var + 1e-5)), 1e-5);
    EXPECT_LE(max_abs_diff(norm->bn->running_mean, 0.05 * mean), 1e-6);
    EXPECT_LE(max_abs_diff(norm->bn->running_var, 0.95 + 0.05 * f.var(0, true)), 1e-5);
    // A dense batch norm over the whole grid (zeros at inactive sites) has other statistics.
    torch::nn::BatchNorm3d dense(torch::nn::BatchNormOptions(4).momentum(0.05));
    const auto idx = grid_indices(*sites, 1);
    const torch::Tensor dense_y = at_sites(dense->forward(dense_from_sites(f, idx, shape)), idx);
    EXPECT_GT(max_abs_diff(dense_y, y), 0.5);
    // Eval mode normalises with the running statistics.
    norm->eval();
    const torch::Tensor e = norm->forward(SparseTensor(f, sites, manager)).features();
    EXPECT_LE(
        max_abs_diff(e, (f - norm->bn->running_mean) / torch::sqrt(norm->bn->running_var + 1e-5)),
        1e-5);
}

TEST(SparseTensorOps, CatAndAddNeedTheSameCoordinateSet) {
    auto manager = std::make_shared<CoordinateManager>(2);
    auto fine = manager->insert(random_sites({5, 5}, 0.6, 12));
    auto coarse = manager->coarser(*fine, {2, 2});
    const SparseTensor a(torch::ones({fine->size(), 2}), fine, manager);
    const SparseTensor b(torch::full({fine->size(), 3}, 2.f), fine, manager);
    const SparseTensor c(torch::ones({coarse->size(), 2}), coarse, manager);
    const SparseTensor ab = cat(a, b);
    EXPECT_EQ(ab.channels(), 5);
    EXPECT_EQ(ab.features()[0][4].item<float>(), 2.f);
    EXPECT_EQ(add(a, a).features().sum().item<float>(), 4.f * static_cast<float>(fine->size()));
    EXPECT_THROW(cat(a, c), InvalidArgument);
    EXPECT_THROW(add(a, c), InvalidArgument);
    EXPECT_THROW(SparseTensor(torch::ones({fine->size() + 1, 2}), fine, manager), InvalidArgument);
    EXPECT_EQ(manager->coarser(*fine, {2, 2}), coarse);  // one set per tensor stride
    EXPECT_EQ(a.coordinates().sizes(), (std::vector<int64_t>{fine->size(), 3}));
}

}  // namespace
}  // namespace gmf::models::sparse::conv_test
