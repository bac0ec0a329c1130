// SPDX-License-Identifier: MIT
#include <sstream>
#include <utility>

#include "gmf/core/error.hpp"
#include "gmf/models/sparse/sparse_tensor.hpp"

namespace gmf::models::sparse {

namespace {

std::string sparse_shape(const torch::Tensor& t) {
    std::ostringstream s;
    s << t.sizes();
    return s.str();
}

std::string stride_text(const std::vector<int64_t>& s) {
    std::string out = "[";
    for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
    return out + "]";
}

torch::Tensor index_tensor(const std::vector<int64_t>& v, const torch::Device& device) {
    torch::Tensor t = torch::empty({static_cast<int64_t>(v.size())}, torch::kInt64);
    std::copy(v.begin(), v.end(), t.data_ptr<int64_t>());
    return t.to(device);
}

void require_same_sites(const SparseTensor& a, const SparseTensor& b, const char* what) {
    if (a.coordinate_set_ptr() != b.coordinate_set_ptr()) {
        throw InvalidArgument(
            std::string(what) + ": the tensors are on different coordinate sets (strides " +
            stride_text(a.tensor_stride()) + " and " + stride_text(b.tensor_stride()) + ")");
    }
}

}  // namespace

CoordinateManager::CoordinateManager(int dimension) : dimension_(dimension) {
    if (dimension < 1) {
        throw InvalidArgument("CoordinateManager: dimension " + std::to_string(dimension) + " < 1");
    }
}

std::shared_ptr<const CoordinateSet> CoordinateManager::insert(CoordinateSet set) {
    set.validate("CoordinateManager::insert");
    if (set.dimension != dimension_) {
        throw InvalidArgument("CoordinateManager::insert: set of dimension " +
                              std::to_string(set.dimension) + " in a manager of dimension " +
                              std::to_string(dimension_));
    }
    if (sets_.count(set.tensor_stride) != 0) {
        throw InvalidArgument("CoordinateManager::insert: a set at tensor stride " +
                              stride_text(set.tensor_stride) + " exists already");
    }
    auto ptr = std::make_shared<const CoordinateSet>(std::move(set));
    sets_.emplace(ptr->tensor_stride, ptr);
    return ptr;
}

std::shared_ptr<const CoordinateSet> CoordinateManager::find(
    const std::vector<int64_t>& tensor_stride) const {
    const auto it = sets_.find(tensor_stride);
    return it == sets_.end() ? nullptr : it->second;
}

std::shared_ptr<const CoordinateSet> CoordinateManager::coarser(
    const CoordinateSet& in, const std::vector<int64_t>& stride) {
    std::vector<int64_t> ts(in.tensor_stride);
    for (size_t d = 0; d < ts.size() && d < stride.size(); ++d) ts[d] *= stride[d];
    if (auto existing = find(ts)) return existing;
    auto ptr = std::make_shared<const CoordinateSet>(strided(in, stride));
    sets_.emplace(ptr->tensor_stride, ptr);
    return ptr;
}

const DeviceKernelMap& CoordinateManager::kernel_map(const CoordinateSet& in,
                                                     const CoordinateSet& out,
                                                     const KernelRegion& region, bool transposed,
                                                     const torch::Device& device) {
    MapKey key{in.tensor_stride, out.tensor_stride, region.kernel_size,
               region.dilation,  transposed,        device.str()};
    const auto it = maps_.find(key);
    if (it != maps_.end()) return it->second;
    // A transposed map is the swapped map of the convolution it undoes; share the CPU pairs.
    const KernelMap pairs = transposed ? swap_in_out(sparse::kernel_map(out, in, region))
                                       : sparse::kernel_map(in, out, region);
    DeviceKernelMap m;
    m.in = index_tensor(pairs.in, device);
    m.out = index_tensor(pairs.out, device);
    m.begin = pairs.begin;
    return maps_.emplace(std::move(key), std::move(m)).first->second;
}

SparseTensor::SparseTensor(torch::Tensor features, std::shared_ptr<const CoordinateSet> coordinates,
                           std::shared_ptr<CoordinateManager> manager)
    : features_(std::move(features)),
      coordinates_(std::move(coordinates)),
      manager_(std::move(manager)) {
    if (!coordinates_ || !manager_) throw InvalidArgument("SparseTensor: no coordinate set");
    if (!features_.defined() || features_.dim() != 2 || features_.size(0) != coordinates_->size()) {
        throw InvalidArgument("SparseTensor: features " +
                              (features_.defined() ? sparse_shape(features_) : "undefined") +
                              ", expected [" + std::to_string(coordinates_->size()) + ", C]");
    }
}

torch::Tensor SparseTensor::coordinates() const {
    const CoordinateSet& c = *coordinates_;
    torch::Tensor t = torch::empty({c.size(), c.columns()}, torch::kInt32);
    std::copy(c.coords.begin(), c.coords.end(), t.data_ptr<int32_t>());
    return t;
}

SparseTensor SparseTensor::with_features(torch::Tensor features) const {
    return SparseTensor(std::move(features), coordinates_, manager_);
}

VoxelizedInput voxelize(const torch::Tensor& points, const torch::Tensor& batch,
                        const torch::Tensor& features, double voxel_size, FeatureRule rule) {
    if (!points.defined() || points.dim() != 2 || points.size(1) < 1) {
        throw InvalidArgument("voxelize: points " +
                              (points.defined() ? sparse_shape(points) : "undefined") +
                              ", expected [N, D]");
    }
    const int64_t n = points.size(0);
    const auto dimension = static_cast<int>(points.size(1));
    if (!features.defined() || features.dim() != 2 || features.size(0) != n) {
        throw InvalidArgument("voxelize: features " +
                              (features.defined() ? sparse_shape(features) : "undefined") +
                              ", expected [" + std::to_string(n) + ", C]");
    }
    const torch::Tensor p = points.to(torch::kCPU, torch::kFloat64).contiguous();
    torch::Tensor b;
    if (batch.defined()) {
        if (batch.dim() != 1 || batch.size(0) != n) {
            throw InvalidArgument("voxelize: batch " + sparse_shape(batch) + ", expected [" +
                                  std::to_string(n) + "]");
        }
        b = batch.to(torch::kCPU, torch::kInt64).contiguous();
    }
    Quantization q = quantize(p.data_ptr<double>(), b.defined() ? b.data_ptr<int64_t>() : nullptr,
                              n, dimension, voxel_size);
    const torch::Device device = features.device();
    VoxelizedInput v;
    v.inverse = index_tensor(q.inverse, device);
    v.unique_index = index_tensor(q.unique_index, device);
    const int64_t m = q.coordinates.size();
    torch::Tensor f;
    if (rule == FeatureRule::kFirst) {
        f = features.index_select(0, v.unique_index);
    } else {
        const torch::Tensor sum = torch::zeros({m, features.size(1)}, features.options())
                                      .index_add(0, v.inverse, features);
        const torch::Tensor count =
            torch::zeros({m}, features.options())
                .index_add(0, v.inverse, torch::ones({n}, features.options()));
        f = sum / count.unsqueeze(1);
    }
    auto manager = std::make_shared<CoordinateManager>(dimension);
    auto set = manager->insert(std::move(q.coordinates));
    v.tensor = SparseTensor(f, std::move(set), std::move(manager));
    return v;
}

torch::Tensor slice(const SparseTensor& x, const torch::Tensor& inverse) {
    return x.features().index_select(0, inverse);
}

SparseTensor cat(const SparseTensor& a, const SparseTensor& b) {
    require_same_sites(a, b, "sparse cat");
    return a.with_features(torch::cat({a.features(), b.features()}, 1));
}

SparseTensor add(const SparseTensor& a, const SparseTensor& b) {
    require_same_sites(a, b, "sparse add");
    return a.with_features(a.features() + b.features());
}

SparseTensor relu(const SparseTensor& x) { return x.with_features(torch::relu(x.features())); }

}  // namespace gmf::models::sparse
