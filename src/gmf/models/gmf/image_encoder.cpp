// SPDX-License-Identifier: MIT
#include "gmf/models/gmf/image_encoder.hpp"

#include <caffe2/serialize/inline_container.h>
#include <torch/script.h>

#include <map>
#include <memory>
#include <sstream>

#include "gmf/core/error.hpp"

namespace gmf::models {

namespace nn = torch::nn;

namespace {

nn::Conv2d resnet_conv(int64_t in, int64_t out, int64_t k, int64_t stride, int64_t padding) {
    return nn::Conv2d(nn::Conv2dOptions(in, out, k).stride(stride).padding(padding).bias(false));
}

// torchvision's _make_layer: the first block strides and, when the shape changes, downsamples.
nn::Sequential resnet_layer(int64_t in_planes, int64_t planes, int64_t blocks, int64_t stride) {
    nn::Sequential layer;
    layer->push_back(ResNetBasicBlock(in_planes, planes, stride));
    for (int64_t i = 1; i < blocks; ++i) layer->push_back(ResNetBasicBlock(planes, planes, 1));
    return layer;
}

// Whether a torchvision key belongs to the part of ResNet34 the encoder does not build.
bool beyond_layer2(const std::string& key) {
    for (const char* prefix : {"layer3.", "layer4.", "fc.", "avgpool."}) {
        if (key.rfind(prefix, 0) == 0) return true;
    }
    return false;
}

bool ends_with_num_batches_tracked(const std::string& key) {
    static const std::string suffix = "num_batches_tracked";
    return key.size() >= suffix.size() &&
           key.compare(key.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// A zip archive with constants.pkl is TorchScript (torch.jit.save); torch.save writes data.pkl
// only. Anything that is not a zip (e.g. the legacy torch.save format) is not TorchScript.
bool is_torchscript_archive(const std::filesystem::path& path) {
    try {
        caffe2::serialize::PyTorchStreamReader reader(path.string());
        return reader.hasRecord("constants.pkl");
    } catch (const c10::Error&) {
        return false;
    }
}

}  // namespace

// ---- BasicBlock ---------------------------------------------------------------------------

ResNetBasicBlockImpl::ResNetBasicBlockImpl(int64_t in_planes_, int64_t planes_, int64_t stride_)
    : in_planes(in_planes_), planes(planes_), stride(stride_) {
    reset();
}

void ResNetBasicBlockImpl::reset() {
    // torchvision's assignment order: conv1, bn1, (relu), conv2, bn2, downsample.
    conv1 = register_module("conv1", resnet_conv(in_planes, planes, 3, stride, 1));
    bn1 = register_module("bn1", nn::BatchNorm2d(planes));
    conv2 = register_module("conv2", resnet_conv(planes, planes, 3, 1, 1));
    bn2 = register_module("bn2", nn::BatchNorm2d(planes));
    downsample = nullptr;
    if (stride != 1 || in_planes != planes) {
        downsample = register_module(
            "downsample",
            nn::Sequential(resnet_conv(in_planes, planes, 1, stride, 0), nn::BatchNorm2d(planes)));
    }
}

torch::Tensor ResNetBasicBlockImpl::forward(const torch::Tensor& x) {
    torch::Tensor out = torch::relu(bn1->forward(conv1->forward(x)));
    out = bn2->forward(conv2->forward(out));
    out = out + (downsample ? downsample->forward(x) : x);
    return torch::relu(out);
}

// ---- the trunk ----------------------------------------------------------------------------

ResNet34Layer2Impl::ResNet34Layer2Impl(int64_t in_channels_) : in_channels(in_channels_) {
    reset();
}

void ResNet34Layer2Impl::reset() {
    if (in_channels <= 0) {
        throw InvalidArgument("ResNet34Layer2: in_channels = " + std::to_string(in_channels) +
                              ": must be positive");
    }
    conv1 = register_module("conv1", resnet_conv(in_channels, 64, 7, 2, 3));
    bn1 = register_module("bn1", nn::BatchNorm2d(64));
    layer1 = register_module("layer1", resnet_layer(64, 64, 3, 1));  // ResNet34: [3, 4, 6, 3]
    layer2 = register_module("layer2", resnet_layer(64, kOutChannels, 4, 2));
    reset_parameters();
}

void ResNet34Layer2Impl::reset_parameters() {
    torch::NoGradGuard no_grad;
    for (const auto& m : modules(/*include_self=*/false)) {
        if (auto* conv = m->as<nn::Conv2d>()) {
            nn::init::kaiming_normal_(conv->weight, 0.0, torch::kFanOut, torch::kReLU);
        } else if (auto* bn = m->as<nn::BatchNorm2d>()) {
            nn::init::ones_(bn->weight);
            nn::init::zeros_(bn->bias);
        }
    }
}

torch::Tensor ResNet34Layer2Impl::forward(const torch::Tensor& images) {
    if (!images.defined() || images.dim() != 4 || images.size(1) != in_channels) {
        std::ostringstream shape;
        if (images.defined()) shape << images.sizes();
        throw InvalidArgument("ImageEncoder: images have shape " +
                              (images.defined() ? shape.str() : std::string("undefined")) +
                              ", expected [B, " + std::to_string(in_channels) + ", H, W]");
    }
    torch::Tensor x = torch::relu(bn1->forward(conv1->forward(images)));                      // /2
    x = torch::max_pool2d(x, /*kernel_size=*/{3, 3}, /*stride=*/{2, 2}, /*padding=*/{1, 1});  // /4
    return layer2->forward(layer1->forward(x));                                               // /8
}

// ---- the encoder --------------------------------------------------------------------------

ImageEncoderImpl::ImageEncoderImpl(const ImageEncoderOptions& options_) : options(options_) {
    reset();
}

void ImageEncoderImpl::reset() {
    backbone = register_module("backbone", ResNet34Layer2(3));
    apply_frozen();
}

void ImageEncoderImpl::apply_frozen() {
    for (auto& p : backbone->parameters()) p.set_requires_grad(!options.frozen());
    if (options.frozen()) backbone->eval();
}

void ImageEncoderImpl::train(bool on) {
    nn::Module::train(on);
    if (options.frozen()) backbone->eval();
}

torch::Tensor ImageEncoderImpl::forward(const torch::Tensor& images) {
    return backbone->forward(images);
}

torch::Tensor ImageEncoderImpl::tokens(const torch::Tensor& images) {
    const torch::Tensor f = forward(images);
    return f.reshape({f.size(0), f.size(1), f.size(2) * f.size(3)}).permute({0, 2, 1});
}

// ---- weights ------------------------------------------------------------------------------

TensorDict read_resnet_weights(const std::filesystem::path& path) {
    if (!std::filesystem::exists(path)) {
        throw IoError(path.string() + ": no such file (torchvision resnet34 weights)");
    }
    if (!is_torchscript_archive(path)) return read_tensor_dict(path);
    torch::jit::Module script;
    try {
        script = torch::jit::load(path.string(), torch::kCPU);
    } catch (const c10::Error& e) {
        const std::string msg = e.what_without_backtrace();
        throw FormatError(path.string() + ": a TorchScript archive that LibTorch cannot load: " +
                          msg.substr(0, msg.find('\n')));
    }
    TensorDict out;
    for (const auto& p : script.named_parameters(/*recurse=*/true)) {
        out.emplace_back(p.name, p.value);
    }
    for (const auto& b : script.named_buffers(/*recurse=*/true)) out.emplace_back(b.name, b.value);
    if (out.empty()) {
        throw FormatError(path.string() + ": a TorchScript archive without parameters");
    }
    return out;
}

void load_resnet_weights(ResNet34Layer2Impl& trunk, const TensorDict& weights,
                         const std::string& source) {
    std::map<std::string, torch::Tensor> own;
    for (const auto& [key, tensor] : state_dict(trunk)) own[key] = tensor;
    TensorDict kept;
    std::map<std::string, bool> seen;
    for (const auto& [key, tensor] : weights) {
        if (beyond_layer2(key)) continue;
        if (!own.count(key)) {
            throw FormatError(source + ": key '" + key +
                              "' is not a torchvision resnet34 key up to layer2 (expected names "
                              "such as conv1.weight, layer1.0.bn1.running_mean; layer3, layer4 "
                              "and fc are ignored)");
        }
        kept.emplace_back(key, tensor);
        seen[key] = true;
    }
    for (const auto& [key, tensor] : own) {
        if (!seen.count(key) && ends_with_num_batches_tracked(key)) {
            kept.emplace_back(key, torch::zeros_like(tensor));  // what PyTorch's BN fills in
        }
    }
    load_state_dict(trunk, kept, source);  // strict: names the first missing key, checks shapes
}

void load_resnet_weights(ResNet34Layer2Impl& trunk, const std::filesystem::path& path) {
    load_resnet_weights(trunk, read_resnet_weights(path), path.string());
}

}  // namespace gmf::models
