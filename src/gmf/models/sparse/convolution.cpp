// SPDX-License-Identifier: MIT
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "gmf/core/error.hpp"
#include "gmf/models/sparse/convolution.hpp"

namespace gmf::models::sparse {

namespace {

// Offsets are processed in groups whose gathered rows hold at most this many values (in + out
// channels): one index_select and one index_add_ per group instead of per offset (a 6-D kernel
// has 729 offsets, most with a handful of pairs), with bounded scratch memory (32 MB in float).
constexpr int64_t kConvGroupValues = int64_t{1} << 23;
// Offsets of a group run on several threads only from this many multiply-adds (about 1 ms on one
// core): waking a second thread on the shared 2-core VMs can cost a scheduler time slice.
constexpr int64_t kParallelMacs = int64_t{1} << 25;

// [first, last) offset ranges, each with at most kConvGroupValues gathered values (an offset
// that alone exceeds it forms its own group).
std::vector<std::pair<int64_t, int64_t>> conv_offset_groups(const std::vector<int64_t>& begin,
                                                            int64_t row_values) {
    std::vector<std::pair<int64_t, int64_t>> groups;
    const auto volume = static_cast<int64_t>(begin.size()) - 1;
    const int64_t max_pairs =
        std::max<int64_t>(1, kConvGroupValues / std::max<int64_t>(1, row_values));
    int64_t first = 0;
    while (first < volume) {
        int64_t last = first + 1;
        while (last < volume && begin[last + 1] - begin[first] <= max_pairs) ++last;
        if (begin[last] > begin[first]) groups.emplace_back(first, last);
        first = last;
    }
    return groups;
}

// Calls body(k) for each offset in [first, last) that has pairs. On the CPU the offsets run in
// parallel with single-threaded GEMMs: OpenBLAS's own threading on hundreds of small GEMMs costs
// more in synchronisation than it computes (729 GEMMs [71, 256]·[256, 256]: 5.3 s threaded vs
// 0.15 s on one thread, measured on the 2-core VM). Each offset writes its own rows, so the result
// does not depend on the schedule.
template <class Body>
void conv_for_each_offset(const std::vector<int64_t>& begin, int64_t first, int64_t last,
                          bool parallel, const Body& body) {
    std::vector<int64_t> ks;
    for (int64_t k = first; k < last; ++k) {
        if (begin[k + 1] > begin[k]) ks.push_back(k);
    }
    if (!parallel || ks.size() < 2) {
        // One BLAS thread here too: a threaded GEMM may split its sums differently from a
        // single-threaded one (the kernel gradient's long reductions differed by 4e-4), and the
        // result must not depend on the thread count. omp_set_num_threads is per calling thread.
#ifdef _OPENMP
        const int before = omp_get_max_threads();
        omp_set_num_threads(1);
#endif
        for (int64_t k : ks) body(k);
#ifdef _OPENMP
        omp_set_num_threads(before);
#endif
        return;
    }
    // Largest first, so that dynamic scheduling ends balanced.
    std::stable_sort(ks.begin(), ks.end(), [&](int64_t a, int64_t b) {
        return begin[a + 1] - begin[a] > begin[b + 1] - begin[b];
    });
    const auto n = static_cast<int64_t>(ks.size());
#pragma omp parallel for schedule(dynamic, 1)
    for (int64_t j = 0; j < n; ++j) body(ks[static_cast<size_t>(j)]);
}

class SparseConvolutionFunction : public torch::autograd::Function<SparseConvolutionFunction> {
   public:
    static torch::Tensor forward(torch::autograd::AutogradContext* ctx,
                                 const torch::Tensor& features, const torch::Tensor& kernel,
                                 const torch::Tensor& in_index, const torch::Tensor& out_index,
                                 std::vector<int64_t> begin, int64_t out_size) {
        // Detached: the GEMMs may run on worker threads, where grad mode is on by default.
        const torch::Tensor f = features.detach();
        const torch::Tensor w = kernel.detach();
        const int64_t c_out = w.size(2);
        torch::Tensor out = torch::zeros({out_size, c_out}, f.options());
        for (const auto& [first, last] : conv_offset_groups(begin, w.size(1) + c_out)) {
            const int64_t p0 = begin[first];
            const int64_t np = begin[last] - p0;
            const bool parallel = f.device().is_cpu() && np * w.size(1) * c_out >= kParallelMacs;
            const torch::Tensor gathered = f.index_select(0, in_index.narrow(0, p0, np));
            torch::Tensor products = torch::empty({np, c_out}, f.options());
            conv_for_each_offset(begin, first, last, parallel, [&](int64_t k) {
                const int64_t n = begin[k + 1] - begin[k];
                const int64_t r = begin[k] - p0;
                torch::Tensor dst = products.narrow(0, r, n);
                torch::mm_out(dst, gathered.narrow(0, r, n), w[k]);
            });
            out.index_add_(0, out_index.narrow(0, p0, np), products);
        }
        ctx->save_for_backward({features, kernel, in_index, out_index});
        ctx->saved_data["begin"] = c10::IValue(begin);
        return out;
    }

    static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::tensor_list grads) {
        const auto saved = ctx->get_saved_variables();
        const torch::Tensor f = saved[0].detach();
        const torch::Tensor w = saved[1].detach();
        const torch::Tensor& in_index = saved[2];
        const torch::Tensor& out_index = saved[3];
        const std::vector<int64_t> begin = ctx->saved_data["begin"].toIntVector();
        const torch::Tensor grad_out = grads[0].detach().contiguous();
        const bool need_features = ctx->needs_input_grad(0);
        const bool need_kernel = ctx->needs_input_grad(1);
        const int64_t c_in = w.size(1);
        const int64_t c_out = w.size(2);
        torch::Tensor grad_features = need_features ? torch::zeros_like(f) : torch::Tensor();
        torch::Tensor grad_kernel = need_kernel ? torch::zeros_like(w) : torch::Tensor();
        for (const auto& [first, last] : conv_offset_groups(begin, 2 * c_in + c_out)) {
            const int64_t p0 = begin[first];
            const int64_t np = begin[last] - p0;
            const bool parallel = f.device().is_cpu() && np * c_in * c_out >= kParallelMacs;
            const torch::Tensor in_rows = in_index.narrow(0, p0, np);
            const torch::Tensor grad_rows = grad_out.index_select(0, out_index.narrow(0, p0, np));
            const torch::Tensor gathered =
                need_kernel ? f.index_select(0, in_rows) : torch::Tensor();
            torch::Tensor grad_gathered =
                need_features ? torch::empty({np, c_in}, f.options()) : torch::Tensor();
            conv_for_each_offset(begin, first, last, parallel, [&](int64_t k) {
                const int64_t n = begin[k + 1] - begin[k];
                const int64_t r = begin[k] - p0;
                const torch::Tensor g = grad_rows.narrow(0, r, n);
                if (need_features) {
                    torch::Tensor dst = grad_gathered.narrow(0, r, n);
                    torch::mm_out(dst, g, w[k].t());
                }
                if (need_kernel) {
                    torch::Tensor dst = grad_kernel[k];
                    torch::mm_out(dst, gathered.narrow(0, r, n).t(), g);
                }
            });
            if (need_features) grad_features.index_add_(0, in_rows, grad_gathered);
        }
        return {grad_features,   grad_kernel,     torch::Tensor(),
                torch::Tensor(), torch::Tensor(), torch::Tensor()};
    }
};

std::string conv_stride_text(const std::vector<int64_t>& s) {
    std::string out = "[";
    for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
    return out + "]";
}

}  // namespace

torch::Tensor sparse_convolution(const torch::Tensor& features, const torch::Tensor& kernel,
                                 const DeviceKernelMap& map, int64_t out_size) {
    if (features.dim() != 2 || kernel.dim() != 3 || kernel.size(0) != map.volume() ||
        kernel.size(1) != features.size(1)) {
        std::ostringstream s;
        s << "sparse_convolution: features " << features.sizes() << ", kernel " << kernel.sizes()
          << ", map of " << map.volume() << " offsets";
        throw InvalidArgument(s.str());
    }
    return SparseConvolutionFunction::apply(features, kernel, map.in, map.out, map.begin, out_size);
}

SparseConvolutionImpl::SparseConvolutionImpl(const SparseConvolutionOptions& options_)
    : options(options_) {
    reset();
}

int64_t SparseConvolutionImpl::volume() const {
    int64_t v = 1;
    for (int64_t d = 0; d < options.dimension(); ++d) v *= options.kernel_size();
    return v;
}

void SparseConvolutionImpl::reset() {
    require(options.in_channels() > 0 && options.out_channels() > 0,
            "SparseConvolution: channels must be positive");
    require(options.kernel_size() > 0 && options.dimension() > 0 && options.stride() > 0 &&
                options.dilation() > 0,
            "SparseConvolution: kernel size, dimension, stride, dilation must be positive");
    // ME stores a 1-offset, stride-1 kernel as a plain matrix (its use_mm path).
    const bool matrix = volume() == 1 && options.stride() == 1;
    kernel = register_parameter(
        "kernel", matrix ? torch::empty({options.in_channels(), options.out_channels()})
                         : torch::empty({volume(), options.in_channels(), options.out_channels()}));
    if (options.bias()) {
        bias = register_parameter("bias", torch::empty({1, options.out_channels()}));
    } else {
        bias = torch::Tensor();
    }
    reset_parameters();
}

void SparseConvolutionImpl::reset_parameters() {
    torch::NoGradGuard no_grad;
    const double n =
        static_cast<double>(volume()) *
        static_cast<double>(options.transposed() ? options.out_channels() : options.in_channels());
    const double bound = 1.0 / std::sqrt(n);
    kernel.uniform_(-bound, bound);
    if (bias.defined()) bias.uniform_(-bound, bound);
}

torch::Tensor SparseConvolutionImpl::kernel_stack() const {
    return kernel.dim() == 2 ? kernel.unsqueeze(0) : kernel;
}

SparseTensor SparseConvolutionImpl::forward(const SparseTensor& x) {
    if (x.dimension() != options.dimension() || x.channels() != options.in_channels()) {
        throw InvalidArgument(
            "SparseConvolution: input of dimension " + std::to_string(x.dimension()) + " with " +
            std::to_string(x.channels()) + " channels, the layer expects " +
            std::to_string(options.dimension()) + " and " + std::to_string(options.in_channels()));
    }
    CoordinateManager& manager = *x.manager();
    const auto d = static_cast<size_t>(options.dimension());
    const std::vector<int64_t> stride(d, options.stride());
    std::shared_ptr<const CoordinateSet> out_set;
    if (!options.transposed()) {
        out_set = options.stride() == 1 ? x.coordinate_set_ptr()
                                        : manager.coarser(x.coordinate_set(), stride);
    } else {
        std::vector<int64_t> ts(x.tensor_stride());
        for (auto& s : ts) {
            if (s % options.stride() != 0) {
                throw InvalidArgument("SparseConvolution (transposed): tensor stride " +
                                      conv_stride_text(x.tensor_stride()) +
                                      " is not divisible by the stride " +
                                      std::to_string(options.stride()));
            }
            s /= options.stride();
        }
        out_set = manager.find(ts);
        if (!out_set) {
            throw InvalidArgument(
                "SparseConvolution (transposed): no coordinate set at tensor "
                "stride " +
                conv_stride_text(ts) + "; a transposed convolution returns to an existing level");
        }
    }
    torch::Tensor out;
    if (kernel.dim() == 2) {
        out = x.features().mm(kernel);
    } else {
        const KernelRegion region(options.dimension(), options.kernel_size(), options.dilation());
        const DeviceKernelMap& map = manager.kernel_map(
            x.coordinate_set(), *out_set, region, options.transposed(), x.features().device());
        out = sparse_convolution(x.features(), kernel, map, out_set->size());
    }
    if (bias.defined()) out = out + bias;
    return SparseTensor(out, out_set, x.manager());
}

SparseBatchNormImpl::SparseBatchNormImpl(const SparseBatchNormOptions& options_)
    : options(options_) {
    reset();
}

void SparseBatchNormImpl::reset() {
    bn = register_module("bn",
                         torch::nn::BatchNorm1d(torch::nn::BatchNormOptions(options.num_features())
                                                    .eps(options.eps())
                                                    .momentum(options.momentum())));
}

SparseTensor SparseBatchNormImpl::forward(const SparseTensor& x) {
    return x.with_features(bn->forward(x.features()));
}

}  // namespace gmf::models::sparse
