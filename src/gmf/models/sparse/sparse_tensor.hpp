// SPDX-License-Identifier: MIT
// A sparse tensor for the generalised sparse convolution (issue 3 item 4): features [M, C] on any
// torch::Device, attached to an integer coordinate set [M, 1 + D] at a tensor stride that a
// CoordinateManager owns. The manager keeps one coordinate set per tensor stride (so a transposed
// convolution returns to exactly the set an encoder level used, and U-Net skips line up row for
// row) and caches kernel maps, as MinkowskiEngine's CoordinateManager does. Coordinates and maps
// are built on the CPU (integer hashing); the maps' index tensors are copied once per device.
#pragma once

#include <torch/torch.h>

#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "gmf/models/sparse/kernel_map.hpp"

namespace gmf::models::sparse {

// A kernel map's pairs as index tensors on one device, for the gather–GEMM–scatter.
struct DeviceKernelMap {
    torch::Tensor in;            // [P] int64, rows of the input features
    torch::Tensor out;           // [P] int64, rows of the output features
    std::vector<int64_t> begin;  // volume + 1: offset k owns pairs [begin[k], begin[k + 1])
    int64_t volume() const { return static_cast<int64_t>(begin.size()) - 1; }
    int64_t num_pairs() const { return begin.empty() ? 0 : begin.back(); }
};

class CoordinateManager {
   public:
    explicit CoordinateManager(int dimension);

    int dimension() const { return dimension_; }

    // Registers a set (usually the quantised input, tensor stride 1). Throws InvalidArgument
    // when it is malformed or another set already has its tensor stride.
    std::shared_ptr<const CoordinateSet> insert(CoordinateSet set);
    // The set at a tensor stride, or nullptr.
    std::shared_ptr<const CoordinateSet> find(const std::vector<int64_t>& tensor_stride) const;
    // The set at in.tensor_stride · stride, made from `in` on first use (strided()).
    std::shared_ptr<const CoordinateSet> coarser(const CoordinateSet& in,
                                                 const std::vector<int64_t>& stride);

    // The pairs of a convolution from `in` to `out` with `region` (kernel_map()), or with
    // transposed = true those of the transposed convolution from the coarse `in` back to the fine
    // `out` (the map of the convolution out → in, swapped). Built once, cached per device.
    const DeviceKernelMap& kernel_map(const CoordinateSet& in, const CoordinateSet& out,
                                      const KernelRegion& region, bool transposed,
                                      const torch::Device& device);

   private:
    using MapKey = std::tuple<std::vector<int64_t>, std::vector<int64_t>, std::vector<int64_t>,
                              std::vector<int64_t>, bool, std::string>;
    int dimension_;
    std::map<std::vector<int64_t>, std::shared_ptr<const CoordinateSet>> sets_;
    std::map<MapKey, DeviceKernelMap> maps_;
};

class SparseTensor {
   public:
    SparseTensor() = default;
    // features [M, C] with M = coordinates->size(); throws InvalidArgument otherwise.
    SparseTensor(torch::Tensor features, std::shared_ptr<const CoordinateSet> coordinates,
                 std::shared_ptr<CoordinateManager> manager);

    const torch::Tensor& features() const { return features_; }
    const CoordinateSet& coordinate_set() const { return *coordinates_; }
    const std::shared_ptr<const CoordinateSet>& coordinate_set_ptr() const { return coordinates_; }
    const std::shared_ptr<CoordinateManager>& manager() const { return manager_; }
    const std::vector<int64_t>& tensor_stride() const { return coordinates_->tensor_stride; }
    int dimension() const { return coordinates_->dimension; }
    int64_t size() const { return features_.size(0); }
    int64_t channels() const { return features_.size(1); }
    // [M, 1 + D] int32 on the CPU: batch index, then the D coordinates.
    torch::Tensor coordinates() const;
    // The same sites with other features [M, C'].
    SparseTensor with_features(torch::Tensor features) const;

   private:
    torch::Tensor features_;
    std::shared_ptr<const CoordinateSet> coordinates_;
    std::shared_ptr<CoordinateManager> manager_;
};

// How the features of points that fall into one voxel combine (MinkowskiEngine's
// SparseTensorQuantizationMode): the mean (UNWEIGHTED_AVERAGE) or the first point's
// (RANDOM_SUBSAMPLE, which on the CPU keeps the first point).
enum class FeatureRule { kAverage, kFirst };

// A point set as the input of a sparse network, with the maps between points and voxels.
struct VoxelizedInput {
    SparseTensor tensor;         // stride 1, in a new CoordinateManager
    torch::Tensor inverse;       // [N] int64 on the features' device: the voxel of each point
    torch::Tensor unique_index;  // [M] int64 on the features' device: the first point per voxel
};

// points [N, D] (float or double, any device; quantised in double on the CPU), batch [N] int64
// or undefined (all 0), features [N, C] on the device the tensor should live on. Voxels are
// floor(x / voxel_size). Throws InvalidArgument naming the argument on bad shapes or values.
VoxelizedInput voxelize(const torch::Tensor& points, const torch::Tensor& batch,
                        const torch::Tensor& features, double voxel_size,
                        FeatureRule rule = FeatureRule::kAverage);

// The features of the points from those of their voxels: x.features()[inverse], [N, C]
// (MinkowskiEngine's slice). Differentiable.
torch::Tensor slice(const SparseTensor& x, const torch::Tensor& inverse);

// Channel concatenation [M, C_a + C_b] and elementwise sum of two tensors on the same coordinate
// set (the U-Net skips and residuals); other sets throw InvalidArgument.
SparseTensor cat(const SparseTensor& a, const SparseTensor& b);
SparseTensor add(const SparseTensor& a, const SparseTensor& b);
SparseTensor relu(const SparseTensor& x);

}  // namespace gmf::models::sparse
