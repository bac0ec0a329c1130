// SPDX-License-Identifier: MIT
// GMF's image encoder (spec §3): torchvision's ResNet34 up to layer2 — conv1 (7×7/2), bn1, ReLU,
// max-pool (3×3/2), layer1 (3 BasicBlocks, 64 ch), layer2 (4 BasicBlocks, 128 ch, stride 2) —
// giving a stride-8, 128-channel map (160×120 → 20×15 = 300 tokens). One encoder is shared by the
// two images of a pair. Parameter names are torchvision's (conv1.weight, bn1.running_mean,
// layer1.0.conv1.weight, layer2.0.downsample.0.weight, ...), so an ImageNet resnet34 file loads
// by name; inside GMF the trunk sits under `backbone`, as the reference's ImageEncoder wraps it.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <string>

#include "gmf/models/state_dict.hpp"

namespace gmf::models {

// torchvision's BasicBlock: conv3x3(stride) BN ReLU conv3x3 BN (+ identity or downsample) ReLU.
class ResNetBasicBlockImpl : public torch::nn::Cloneable<ResNetBasicBlockImpl> {
   public:
    ResNetBasicBlockImpl(int64_t in_planes, int64_t planes, int64_t stride);
    void reset() override;
    torch::Tensor forward(const torch::Tensor& x);

    int64_t in_planes, planes, stride;
    torch::nn::Conv2d conv1{nullptr};
    torch::nn::BatchNorm2d bn1{nullptr};
    torch::nn::Conv2d conv2{nullptr};
    torch::nn::BatchNorm2d bn2{nullptr};
    torch::nn::Sequential downsample{nullptr};  // conv1x1(stride) + BN; null when not needed
};
TORCH_MODULE(ResNetBasicBlock);

// ResNet34's stem, layer1 and layer2 with torchvision's names; layer3, layer4, avgpool and fc
// are not built (the reference's forward returns layer2's output).
class ResNet34Layer2Impl : public torch::nn::Cloneable<ResNet34Layer2Impl> {
   public:
    explicit ResNet34Layer2Impl(int64_t in_channels = 3);
    void reset() override;
    // torchvision's init: Conv2d kaiming_normal (fan_out, ReLU), BN weight 1, bias 0.
    void reset_parameters();
    // images [B, in_channels, H, W] -> [B, 128, h, w], h = ⌈⌈⌈H/2⌉/2⌉/2⌉ (stride 8: 15×20 for
    // 120×160).
    torch::Tensor forward(const torch::Tensor& images);

    static constexpr int64_t kOutChannels = 128;
    int64_t in_channels;
    torch::nn::Conv2d conv1{nullptr};
    torch::nn::BatchNorm2d bn1{nullptr};
    torch::nn::Sequential layer1{nullptr};
    torch::nn::Sequential layer2{nullptr};
};
TORCH_MODULE(ResNet34Layer2);

struct ImageEncoderOptions {
    // Frozen: no gradient into the encoder and its BatchNorms always in eval mode (running
    // statistics), whatever train()/eval() the enclosing model is in. The reference trains it.
    TORCH_ARG(bool, frozen) = false;
};

// The reference's ImageEncoder: the trunk under the name `backbone`.
class ImageEncoderImpl : public torch::nn::Cloneable<ImageEncoderImpl> {
   public:
    explicit ImageEncoderImpl(const ImageEncoderOptions& options = {});
    void reset() override;
    // Keeps a frozen backbone in eval mode.
    void train(bool on = true) override;
    // Re-applies options.frozen() (requires_grad) after weights were replaced or options changed.
    void apply_frozen();

    // images [B, 3, H, W] -> feature map [B, 128, h, w].
    torch::Tensor forward(const torch::Tensor& images);
    // The feature map as tokens in row-major raster order: [B, h·w, 128] (the reference's
    // feat.view(B, C, h·w).permute(0, 2, 1)).
    torch::Tensor tokens(const torch::Tensor& images);

    ImageEncoderOptions options;
    ResNet34Layer2 backbone{nullptr};
};
TORCH_MODULE(ImageEncoder);

// The weights of a torchvision resnet34 file as (name, tensor) with torchvision's names:
// - a TorchScript archive (torch.jit.save of torchvision.models.resnet34): its parameters and
//   buffers, recursively;
// - a torch.save'd plain dict of tensors (read_tensor_dict). A file holding an OrderedDict (the
//   torchvision download itself, `resnet34-*.pth`) is a FormatError saying that LibTorch 1.13
//   cannot unpickle it, with the one-line python3 export (state_dict.hpp).
TensorDict read_resnet_weights(const std::filesystem::path& path);

// Copies torchvision resnet34 weights into the trunk. Keys of layer3, layer4 and fc (and
// avgpool) are ignored; every other key of the file must be one of the trunk's; every key of the
// trunk must be in the file (a FormatError names the first missing one) — except the BatchNorms'
// num_batches_tracked, which torchvision's original resnet34-333f7ec4.pth predates and which
// PyTorch itself fills in with 0 (it only matters for momentum = None).
void load_resnet_weights(ResNet34Layer2Impl& trunk, const TensorDict& weights,
                         const std::string& source);
void load_resnet_weights(ResNet34Layer2Impl& trunk, const std::filesystem::path& path);

}  // namespace gmf::models
