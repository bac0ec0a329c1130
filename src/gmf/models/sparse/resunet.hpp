// SPDX-License-Identifier: MIT
// DGR's inlier network, ResUNetBN2C (spec §4), on gmf's sparse convolution. Facts read from the
// reference (chrischoy/DeepGlobalRegistration, model/resunet.py ResUNet2 + ResUNetBN2C,
// model/residual_block.py, model/common.py, config.py), in forward order:
//   conv1    k = conv1_kernel_size (config inlier_conv1_kernel_size = 3), s 1, in -> 32, no bias
//   norm1 BN, block1 (32)
//   conv2    k 3, s 2, 32 -> 64;   norm2, block2        relu -> out_s2 (skip)
//   conv3    k 3, s 2, 64 -> 128;  norm3, block3        relu -> out_s4 (skip)
//   conv4    k 3, s 2, 128 -> 256; norm4, block4        relu -> bottleneck, tensor stride 8
//   conv4_tr k 3, s 2 transposed, 256 -> 128; norm4_tr, block4_tr, relu; cat(·, out_s4) = 256
//   conv3_tr k 3, s 2 transposed, 256 -> 64;  norm3_tr, block3_tr, relu; cat(·, out_s2) = 128
//   conv2_tr k 3, s 2 transposed, 128 -> 64;  norm2_tr, block2_tr, relu; cat(·, out_s1) = 96
//   conv1_tr k 1, 96 -> 64, relu; final k 1, 64 -> out, with bias
// CHANNELS = [32, 64, 128, 256], TR_CHANNELS = [64, 64, 64, 128]; the first level's skip out_s1
// is block1's output. BasicBlockBN: conv1 k 3 -> BN -> relu -> conv2 k 3 -> BN -> + x -> relu,
// both convolutions C -> C, stride 1, no bias. Every norm is ME.MinkowskiBatchNorm (BatchNorm1d
// on the features, eps 1e-5) with bn_momentum = 0.05 (config.py); kernels are hyper-cubes
// (REGION_TYPE HYPER_CUBE), so in 6-D a k = 3 convolution has 3^6 = 729 offsets. Note: the
// reference's 3DMatch training script picks the smaller ResUNetBNF as inlier model; the spec and
// the KITTI script use ResUNetBN2C, built here; `channels` / `tr_channels` select others.
//
// GMF-DGR (spec §3–§4) when constructed with GMFOptions().enabled(true): the network then also
// owns GMF's layers under the reference's names (XiaoshuiHuang/GMF at 72e51f7,
// GMF_DeepGlobalRegistration_fcgf/model/resunet_new.py, class ResUNet2, lines 515–525 and
// 615–626), so a GMF-DGR state_dict_inlier maps key for key: `perceiver_io` (Fusion-2 on the
// stride-8 bottleneck, registered between norm4 and block4 as there), `img_encoder` (ResNet34 to
// layer2) and `image_fusion` (Fusion-1), both after `final`. forward_detailed stays image-free:
// DGR (backbones/dgr.hpp) computes F_i with image_context() and applies fuse_bottleneck() through
// the bottleneck hook.
#pragma once

#include <torch/torch.h>

#include <functional>
#include <vector>

#include "gmf/models/gmf/gmf.hpp"
#include "gmf/models/sparse/convolution.hpp"

namespace gmf::models::sparse {

struct BasicBlockOptions {
    BasicBlockOptions(int64_t channels, int64_t dimension)
        : channels_(channels), dimension_(dimension) {}
    TORCH_ARG(int64_t, channels);
    TORCH_ARG(int64_t, dimension);
    TORCH_ARG(double, bn_momentum) = 0.05;
};

// The reference's BasicBlockBN; names conv1, norm1, conv2, norm2 as in its state_dict.
class BasicBlockImpl : public torch::nn::Cloneable<BasicBlockImpl> {
   public:
    explicit BasicBlockImpl(const BasicBlockOptions& options);
    void reset() override;
    SparseTensor forward(const SparseTensor& x);

    BasicBlockOptions options;
    SparseConvolution conv1{nullptr}, conv2{nullptr};
    SparseBatchNorm norm1{nullptr}, norm2{nullptr};
};
TORCH_MODULE(BasicBlock);

struct ResUNetOptions {
    ResUNetOptions() = default;  // DGR's inlier model: 1 feature in, 1 logit out, 6-D
    TORCH_ARG(int64_t, in_channels) = 1;
    TORCH_ARG(int64_t, out_channels) = 1;
    TORCH_ARG(int64_t, dimension) = 6;
    TORCH_ARG(std::vector<int64_t>, channels) = std::vector<int64_t>({32, 64, 128, 256});
    TORCH_ARG(std::vector<int64_t>, tr_channels) = std::vector<int64_t>({64, 64, 64, 128});
    TORCH_ARG(int64_t, conv1_kernel_size) = 3;
    TORCH_ARG(double, bn_momentum) = 0.05;
};

// Lets a caller replace the bottleneck features (tensor stride 8, channels[3] wide) before the
// decoder: where GMF's Fusion-2 plugs into DGR (spec §4). Must keep the coordinate set and width.
using BottleneckHook = std::function<SparseTensor(const SparseTensor&)>;

struct ResUNetOutput {
    SparseTensor out;         // final: [M, out_channels] at tensor stride 1
    SparseTensor decoder;     // relu(conv1_tr): [M, tr_channels[0]], the per-voxel features
    SparseTensor bottleneck;  // [M_8, channels[3]] at tensor stride 8 (after the hook)
};

class ResUNetImpl : public torch::nn::Cloneable<ResUNetImpl> {
   public:
    // gmf: off (the default) builds the plain network, nothing else.
    explicit ResUNetImpl(const ResUNetOptions& options = {}, const GMFOptions& gmf = {});
    void reset() override;

    // x at tensor stride 1 with in_channels features.
    ResUNetOutput forward_detailed(const SparseTensor& x, const BottleneckHook& hook = nullptr);
    SparseTensor forward(const SparseTensor& x) { return forward_detailed(x).out; }

    // GMF only (InvalidArgument otherwise). F_i = image_fusion(context = source-image tokens,
    // queries = target-image tokens), [B, h·w, C_i], from images [B, 3, H, W]: the reference's
    // image_fusion(p_image, queries_encoder=q_image), p = the source (xyz0).
    torch::Tensor image_context(const torch::Tensor& src_image, const torch::Tensor& tgt_image);
    // The same from a backbone input: its precomputed image tokens when it has them.
    torch::Tensor image_context(const BackboneInput& input);
    // GMF only. Fusion-2 per set: the queries of set b are the features of its bottleneck sites
    // (rows whose batch coordinate is b), the context is F_i[b]; the outputs replace those rows.
    // image_context [B, M_i, C_i] with B > every batch index of `bottleneck`.
    SparseTensor fuse_bottleneck(const SparseTensor& bottleneck,
                                 const torch::Tensor& image_context);

    // Fusion-1's head dim: the reference's image_fusion has cross_dim_head = 64 whatever the
    // point widths are (it fuses 128-wide image tokens only), unlike Fusion-2's gmf.dim_head().
    static constexpr int64_t kImageFusionDimHead = 64;

    ResUNetOptions options;
    GMFOptions gmf_options;
    SparseConvolution conv1{nullptr}, conv2{nullptr}, conv3{nullptr}, conv4{nullptr};
    SparseBatchNorm norm1{nullptr}, norm2{nullptr}, norm3{nullptr}, norm4{nullptr};
    BasicBlock block1{nullptr}, block2{nullptr}, block3{nullptr}, block4{nullptr};
    SparseConvolution conv4_tr{nullptr}, conv3_tr{nullptr}, conv2_tr{nullptr};
    SparseBatchNorm norm4_tr{nullptr}, norm3_tr{nullptr}, norm2_tr{nullptr};
    BasicBlock block4_tr{nullptr}, block3_tr{nullptr}, block2_tr{nullptr};
    SparseConvolution conv1_tr{nullptr}, final{nullptr};
    // GMF only (null otherwise), reference names; see the top of this file.
    FusionLayer perceiver_io{nullptr};  // Fusion-2: queries channels[3] wide, LCPE per gmf.lcpe
    ImageEncoder img_encoder{nullptr};  // ResNet34 to layer2 under `backbone`
    FusionLayer image_fusion{nullptr};  // Fusion-1, no LCPE
};
TORCH_MODULE(ResUNet);

}  // namespace gmf::models::sparse
