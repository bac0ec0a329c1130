// SPDX-License-Identifier: MIT
// The paper's two concatenation baselines (Table 7: "[xyz rgb] concatenation", "plain
// concatenation of texture features"; issue 4 item 5): texture given to a structure backbone
// without any fusion layer, to show what the fusion layers add.
//
//  - rgb: each correspondence becomes [x y z r g b] per end point, 12 numbers
//    [p − m_p, rgb(p), q − m_q, rgb(q)] (m = the pair mean over N, the reference's centring, on
//    the xyz parts only), so layer0 is Conv1d(12, C). rgb is the view the image encoder would see
//    (BackboneInput.src_image: 160×120 by default, values in [0, 1]) sampled bilinearly at the
//    end point's pixel (models/pixel_projection.hpp), 0 where the view did not see the point.
//  - features: the ResNet34-layer2 encoder (models/gmf/image_encoder.hpp, shared by both views,
//    trained) maps each view to [B, 128, 15, 20]; the map is sampled bilinearly at each end
//    point's pixel (0 where unseen) and the two samples are concatenated to F_p right after
//    layer0, then mapped back to C channels by a 1×1 conv: feat = proj([layer0(corr); f_src;
//    f_tgt]), proj = Conv1d(C + 256, C). Why there: it is the first place F_p exists, so the
//    texture passes through every block (PointDSC's β-weighted attention, PointCN's context
//    normalisation), as GMF's Fusion-2 acts from the first block on; concatenating after the last
//    block would leave it to the 3-layer head. The 1×1 conv keeps the blocks' width C, so the
//    rest of the network is the plain backbone's, and a concatenation followed by the first
//    block's 1×1 conv is a linear mix of the parts anyway.
//
// Module names (features): `texture.image_encoder.backbone.*` (torchvision's names, so
// load_resnet_weights works on it) and `texture.proj`; under PointDSC's `encoder`, at the top of
// PointCN. rgb adds no module, only layer0's width.
#pragma once

#include <torch/torch.h>

#include <string>

#include "gmf/models/backbone.hpp"
#include "gmf/models/gmf/image_encoder.hpp"

namespace gmf::models {

// TextureConcat and its names are in backbone.hpp (BackboneConfig::texture_concat).

// layer0's input width: in_dim, or in_dim + 6 for rgb.
int64_t texture_input_dim(int64_t in_dim, TextureConcat mode);

// Throws InvalidArgument naming the field unless input has both images ([B, 3, H, W]) and both
// pixel tensors. Nothing to check for kNone.
void validate_texture_input(const BackboneInput& input, TextureConcat mode, const std::string& who);

// layer0's input, channels last: input.corr for kNone / kFeatures; for kRgb [B, N, 12] =
// [corr[..., 0:3], rgb(src), corr[..., 3:6], rgb(tgt)].
torch::Tensor texture_corr(const BackboneInput& input, TextureConcat mode);

// The "features" baseline's modules.
class TextureFeaturesImpl : public torch::nn::Cloneable<TextureFeaturesImpl> {
   public:
    explicit TextureFeaturesImpl(int64_t channels);
    void reset() override;

    // [B, 2·128, N]: the source view's features at the source pixels, then the target's.
    torch::Tensor sample(const BackboneInput& input);
    // feat [B, C, N], sampled [B, 256, N] -> proj(cat) [B, C, N].
    torch::Tensor fuse(const torch::Tensor& feat, const torch::Tensor& sampled);

    int64_t channels;
    ImageEncoder image_encoder{nullptr};
    torch::nn::Conv1d proj{nullptr};
};
TORCH_MODULE(TextureFeatures);

}  // namespace gmf::models
