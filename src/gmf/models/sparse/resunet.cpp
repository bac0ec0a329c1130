// SPDX-License-Identifier: MIT
#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/models/sparse/resunet.hpp"

namespace gmf::models::sparse {

BasicBlockImpl::BasicBlockImpl(const BasicBlockOptions& options_) : options(options_) { reset(); }

void BasicBlockImpl::reset() {
    const int64_t c = options.channels();
    const auto conv = [&] { return SparseConvolutionOptions(c, c, 3, options.dimension()); };
    const auto norm = [&] { return SparseBatchNormOptions(c).momentum(options.bn_momentum()); };
    conv1 = register_module("conv1", SparseConvolution(conv()));
    norm1 = register_module("norm1", SparseBatchNorm(norm()));
    conv2 = register_module("conv2", SparseConvolution(conv()));
    norm2 = register_module("norm2", SparseBatchNorm(norm()));
}

SparseTensor BasicBlockImpl::forward(const SparseTensor& x) {
    SparseTensor out = relu(norm1->forward(conv1->forward(x)));
    out = norm2->forward(conv2->forward(out));
    return relu(add(out, x));
}

ResUNetImpl::ResUNetImpl(const ResUNetOptions& options_, const GMFOptions& gmf_)
    : options(options_), gmf_options(gmf_) {
    reset();
}

void ResUNetImpl::reset() {
    const std::vector<int64_t>& ch = options.channels();
    const std::vector<int64_t>& tr = options.tr_channels();
    require(ch.size() == 4 && tr.size() == 4,
            "ResUNetOptions: channels and tr_channels need 4 entries each");
    const int64_t d = options.dimension();
    const double m = options.bn_momentum();
    const auto conv = [&](int64_t in, int64_t out, int64_t k, int64_t s) {
        return SparseConvolutionOptions(in, out, k, d).stride(s);
    };
    const auto conv_tr = [&](int64_t in, int64_t out) {
        return SparseConvolutionOptions(in, out, 3, d).stride(2).transposed(true);
    };
    const auto norm = [&](int64_t c) {
        return SparseBatchNorm(SparseBatchNormOptions(c).momentum(m));
    };
    const auto block = [&](int64_t c) {
        return BasicBlock(BasicBlockOptions(c, d).bn_momentum(m));
    };

    // Registration order = the reference's attribute order (its state_dict order).
    conv1 = register_module("conv1", SparseConvolution(conv(options.in_channels(), ch[0],
                                                            options.conv1_kernel_size(), 1)));
    norm1 = register_module("norm1", norm(ch[0]));
    block1 = register_module("block1", block(ch[0]));
    conv2 = register_module("conv2", SparseConvolution(conv(ch[0], ch[1], 3, 2)));
    norm2 = register_module("norm2", norm(ch[1]));
    block2 = register_module("block2", block(ch[1]));
    conv3 = register_module("conv3", SparseConvolution(conv(ch[1], ch[2], 3, 2)));
    norm3 = register_module("norm3", norm(ch[2]));
    block3 = register_module("block3", block(ch[2]));
    conv4 = register_module("conv4", SparseConvolution(conv(ch[2], ch[3], 3, 2)));
    norm4 = register_module("norm4", norm(ch[3]));
    perceiver_io = nullptr;
    img_encoder = nullptr;
    image_fusion = nullptr;
    const bool with_gmf = gmf_options.enabled();
    if (with_gmf) {
        gmf_options.validate();
        // Fusion-2 (the reference's perceiver_io): latent_dim = CHANNELS[4] (channels[3] here),
        // context the 128 image channels, 1 head of gmf.dim_head() (the reference's
        // cross_dim_head = CHANNELS[4] / 2), LCPE (pe = True). The reference's ResUNet2 has no
        // init loop, so these layers keep PyTorch's default init (no xavier, unlike PointDSC).
        perceiver_io =
            register_module("perceiver_io", FusionLayer(fusion2_options(gmf_options, ch[3])));
    }
    block4 = register_module("block4", block(ch[3]));
    conv4_tr = register_module("conv4_tr", SparseConvolution(conv_tr(ch[3], tr[3])));
    norm4_tr = register_module("norm4_tr", norm(tr[3]));
    block4_tr = register_module("block4_tr", block(tr[3]));
    conv3_tr = register_module("conv3_tr", SparseConvolution(conv_tr(ch[2] + tr[3], tr[2])));
    norm3_tr = register_module("norm3_tr", norm(tr[2]));
    block3_tr = register_module("block3_tr", block(tr[2]));
    conv2_tr = register_module("conv2_tr", SparseConvolution(conv_tr(ch[1] + tr[2], tr[1])));
    norm2_tr = register_module("norm2_tr", norm(tr[1]));
    block2_tr = register_module("block2_tr", block(tr[1]));
    conv1_tr = register_module("conv1_tr", SparseConvolution(conv(ch[0] + tr[1], tr[0], 1, 1)));
    final = register_module(
        "final", SparseConvolution(conv(tr[0], options.out_channels(), 1, 1).bias(true)));
    if (with_gmf) {
        img_encoder = register_module(
            "img_encoder",
            ImageEncoder(ImageEncoderOptions().frozen(gmf_options.freeze_image_encoder())));
        // Fusion-1 (image_fusion): latent_dim = dim = 128, cross_dim_head = 64, no LCPE: the same
        // layer as GMF-PointDSC's fusion_layer_1.
        if (gmf_options.fusion1()) {
            image_fusion = register_module(
                "image_fusion",
                FusionLayer(fusion1_options(gmf_options).dim_head(kImageFusionDimHead)));
        }
    }
}

torch::Tensor ResUNetImpl::image_context(const torch::Tensor& src_image,
                                         const torch::Tensor& tgt_image) {
    if (!img_encoder) throw InvalidArgument("ResUNet::image_context: GMF is off");
    return fuse_images(*img_encoder, image_fusion ? image_fusion.get() : nullptr, src_image,
                       tgt_image);
}

torch::Tensor ResUNetImpl::image_context(const BackboneInput& input) {
    if (!img_encoder) throw InvalidArgument("ResUNet::image_context: GMF is off");
    return fuse_images(*img_encoder, image_fusion ? image_fusion.get() : nullptr, input, "ResUNet");
}

SparseTensor ResUNetImpl::fuse_bottleneck(const SparseTensor& bottleneck,
                                          const torch::Tensor& image_context) {
    if (!perceiver_io) throw InvalidArgument("ResUNet::fuse_bottleneck: GMF is off");
    if (!image_context.defined() || image_context.dim() != 3) {
        throw InvalidArgument("ResUNet::fuse_bottleneck: image_context must be [B, M_i, C_i]");
    }
    // Rows by set, in the coordinate set's row order (first occurrence of each strided voxel),
    // which is therefore the token order LCPE's 3-tap neighbourhood runs along. Each set is one
    // sequence of its own: LCPE's zero padding ends at the set's first and last site, and no
    // query attends to another pair's images. (The reference instead sends the whole batch's
    // sites as one sequence against the first pair's images: its collate keeps p_image[0].)
    const CoordinateSet& sites = bottleneck.coordinate_set();
    const int64_t sets = image_context.size(0);
    std::vector<std::vector<int64_t>> rows(static_cast<size_t>(sets));
    for (int64_t i = 0; i < sites.size(); ++i) {
        const int64_t b = sites.row(i)[0];
        if (b < 0 || b >= sets) {
            throw InvalidArgument("ResUNet::fuse_bottleneck: a site has batch index " +
                                  std::to_string(b) + ", image_context has " +
                                  std::to_string(sets) + " sets");
        }
        rows[static_cast<size_t>(b)].push_back(i);
    }
    const torch::Tensor& features = bottleneck.features();
    std::vector<torch::Tensor> index, fused;
    for (int64_t b = 0; b < sets; ++b) {
        const std::vector<int64_t>& r = rows[static_cast<size_t>(b)];
        if (r.empty()) continue;
        // An owning copy: autograd keeps the index for index_select's backward.
        const torch::Tensor idx = torch::tensor(r, torch::kInt64).to(features.device());
        const torch::Tensor queries = features.index_select(0, idx).unsqueeze(0);
        fused.push_back(
            perceiver_io->forward(queries, /*context=*/image_context.narrow(0, b, 1)).squeeze(0));
        index.push_back(idx);
    }
    if (index.empty()) return bottleneck;  // no sites at all
    // Every row belongs to one set, so the scatter overwrites all of them.
    return bottleneck.with_features(
        torch::zeros_like(features).index_copy(0, torch::cat(index), torch::cat(fused)));
}

ResUNetOutput ResUNetImpl::forward_detailed(const SparseTensor& x, const BottleneckHook& hook) {
    // The reference applies relu after each encoder block although the block ends in relu; the
    // skips take the block outputs, which relu leaves unchanged, so one relu is enough here.
    const SparseTensor s1 = block1->forward(norm1->forward(conv1->forward(x)));
    const SparseTensor s2 = block2->forward(norm2->forward(conv2->forward(s1)));
    const SparseTensor s4 = block3->forward(norm3->forward(conv3->forward(s2)));
    SparseTensor s8 = block4->forward(norm4->forward(conv4->forward(s4)));
    if (hook) {
        SparseTensor replaced = hook(s8);
        if (replaced.coordinate_set_ptr() != s8.coordinate_set_ptr() ||
            replaced.channels() != s8.channels()) {
            throw InvalidArgument("ResUNet bottleneck hook: must keep the stride-8 sites and " +
                                  std::to_string(s8.channels()) + " channels");
        }
        s8 = replaced;
    }
    SparseTensor out = block4_tr->forward(norm4_tr->forward(conv4_tr->forward(s8)));
    out = block3_tr->forward(norm3_tr->forward(conv3_tr->forward(cat(out, s4))));
    out = block2_tr->forward(norm2_tr->forward(conv2_tr->forward(cat(out, s2))));
    const SparseTensor decoder = relu(conv1_tr->forward(cat(out, s1)));
    return {final->forward(decoder), decoder, s8};
}

}  // namespace gmf::models::sparse
