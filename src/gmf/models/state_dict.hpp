// SPDX-License-Identifier: MIT
// Weights as a plain dict {reference key: tensor}, the format `torch.save(dict(sd), path)` writes
// and LibTorch 1.13's torch::pickle_load reads (it cannot read an OrderedDict: pytorch#37213).
// Keys are the reference project's state_dict names, so a Python checkpoint loads strictly.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace gmf::models {

// Ordered (key, tensor) pairs, in the file's order.
using TensorDict = std::vector<std::pair<std::string, torch::Tensor>>;

// The module's parameters and buffers in PyTorch's state_dict order: modules in pre-order, each
// with its own parameters, then its own buffers. Names are dotted paths ("encoder.layer0.weight").
TensorDict state_dict(const torch::nn::Module& module);

// Reads a torch.save'd plain dict of tensors (CPU tensors). Throws IoError when the file cannot
// be read, and FormatError naming the file when it is not a dict of str -> tensor. A file whose
// weights sit in an OrderedDict (what `torch.save(model.state_dict())` writes, e.g. the reference
// projects' model_best.pkl), under a key of an outer dict, or in the pre-1.6 format gives a
// FormatError that says so and ends with the one-line python3 command that converts it for the
// file's nesting, e.g. `torch.save(dict(torch.load(p, map_location='cpu')), q)`. Before any tensor
// data is read, each tensor's storage and view are checked against the size of its record in the
// archive (a shorter record is a FormatError, not a read past the buffer); floating tensors with
// NaN or Inf are a FormatError naming the file and the key.
TensorDict read_tensor_dict(const std::filesystem::path& path);

// read_tensor_dict on a file's bytes; `path` names it in messages. The tensors own their data.
TensorDict parse_tensor_dict(std::string_view bytes, const std::filesystem::path& path);

// Writes `dict` as a plain dict that Python's torch.load and read_tensor_dict both read; the write
// is atomic (temp file + rename).
void write_tensor_dict(const std::filesystem::path& path, const TensorDict& dict);

// Copies `dict` into the module's parameters and buffers, strictly: a missing key, an unexpected
// key, a shape mismatch or a non-convertible dtype is a FormatError naming `source` and the key.
// Values are converted to the module's dtype and device.
void load_state_dict(torch::nn::Module& module, const TensorDict& dict, const std::string& source);

// read_tensor_dict(path) + load_state_dict(module, ..., path).
void load_state_dict(torch::nn::Module& module, const std::filesystem::path& path);

// write_tensor_dict(path, state_dict(module)) with tensors moved to the CPU.
void save_state_dict(const torch::nn::Module& module, const std::filesystem::path& path);

}  // namespace gmf::models
