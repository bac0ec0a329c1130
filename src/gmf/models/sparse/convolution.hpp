// SPDX-License-Identifier: MIT
// The generalised sparse convolution (Choy et al. 2019) on LibTorch, for any dimension D and any
// device (issue 3 item 4): out[o] = Σ_k Σ_{(i, o) ∈ map_k} F[i] · W[k] (+ b), computed as
// gather → one GEMM per kernel offset → scatter-add, with a hand-written backward. Strided
// convolutions go to the coarser coordinates floor(x / s)·s; transposed ones return to the finer
// set that the CoordinateManager already holds (MinkowskiEngine's MinkowskiConvolutionTranspose,
// not the generative one). Parameter names and shapes are MinkowskiEngine's (`kernel`
// [K, C_in, C_out], [C_in, C_out] when K = 1 and stride 1; `bias` [1, C_out]), and so is the
// kernel-offset order (coordinates.hpp), so an ME state_dict maps onto these modules key for key.
#pragma once

#include <torch/torch.h>

#include "gmf/models/sparse/sparse_tensor.hpp"

namespace gmf::models::sparse {

// The gather–GEMM–scatter on the pairs of `map`: features [M_in, C_in], kernel [K, C_in, C_out]
// with K = map.volume() -> [out_size, C_out]. Differentiable in features and kernel.
torch::Tensor sparse_convolution(const torch::Tensor& features, const torch::Tensor& kernel,
                                 const DeviceKernelMap& map, int64_t out_size);

struct SparseConvolutionOptions {
    SparseConvolutionOptions(int64_t in_channels, int64_t out_channels, int64_t kernel_size,
                             int64_t dimension)
        : in_channels_(in_channels),
          out_channels_(out_channels),
          kernel_size_(kernel_size),
          dimension_(dimension) {}
    TORCH_ARG(int64_t, in_channels);
    TORCH_ARG(int64_t, out_channels);
    TORCH_ARG(int64_t, kernel_size);  // per axis; K = kernel_size^D offsets (hyper-cube)
    TORCH_ARG(int64_t, dimension);    // D
    TORCH_ARG(int64_t, stride) = 1;   // tensor-stride factor, the same on every axis
    TORCH_ARG(int64_t, dilation) = 1;
    TORCH_ARG(bool, bias) = false;        // ME's default and DGR's: no bias except `final`
    TORCH_ARG(bool, transposed) = false;  // out tensor stride = in tensor stride / stride
};

class SparseConvolutionImpl : public torch::nn::Cloneable<SparseConvolutionImpl> {
   public:
    explicit SparseConvolutionImpl(const SparseConvolutionOptions& options);

    void reset() override;
    // MinkowskiEngine's init: U(−1/√n, 1/√n) with n = K · (C_out if transposed else C_in), for
    // the kernel and the bias.
    void reset_parameters();

    // x at tensor stride s -> stride s·stride (convolution) or s / stride (transposed; throws
    // InvalidArgument when the manager has no set at that stride or s is not divisible).
    SparseTensor forward(const SparseTensor& x);

    // The kernel as [K, C_in, C_out] whatever its stored shape.
    torch::Tensor kernel_stack() const;
    int64_t volume() const;

    SparseConvolutionOptions options;
    torch::Tensor kernel;
    torch::Tensor bias;  // undefined without options.bias
};
TORCH_MODULE(SparseConvolution);

struct SparseBatchNormOptions {
    explicit SparseBatchNormOptions(int64_t num_features) : num_features_(num_features) {}
    TORCH_ARG(int64_t, num_features);
    TORCH_ARG(double, eps) = 1e-5;
    TORCH_ARG(double, momentum) = 0.1;  // DGR passes bn_momentum = 0.05 (config.py)
};

// Batch norm over the active sites only: torch::nn::BatchNorm1d on the features [M, C], so the
// statistics are those of the M sites (not of a dense grid with zeros). The submodule is named
// `bn`, as in ME's MinkowskiBatchNorm (`norm1.bn.running_mean`, ...).
class SparseBatchNormImpl : public torch::nn::Cloneable<SparseBatchNormImpl> {
   public:
    explicit SparseBatchNormImpl(const SparseBatchNormOptions& options);
    void reset() override;
    SparseTensor forward(const SparseTensor& x);

    SparseBatchNormOptions options;
    torch::nn::BatchNorm1d bn{nullptr};
};
TORCH_MODULE(SparseBatchNorm);

}  // namespace gmf::models::sparse
