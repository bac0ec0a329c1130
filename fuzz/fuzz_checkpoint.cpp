// SPDX-License-Identifier: MIT
// The weights reader (models/state_dict.hpp: zip archive, LibTorch's restricted unpickler, the
// storage records) on arbitrary bytes: parse_tensor_dict throws FormatError, or returns tensors
// every byte of which can be read (ASan catches a read past a record: issue 21 item 1), and
// which are finite when floating.
#include <torch/torch.h>

#include <cstdint>

#include "fuzz_check.hpp"
#include "gmf/core/error.hpp"
#include "gmf/models/state_dict.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    gmf::models::TensorDict dict;
    try {
        dict = gmf::models::parse_tensor_dict(gmf::fuzz::as_bytes(data, size), "fuzz.pt");
    } catch (const gmf::FormatError&) {
        return 0;
    }
    for (const auto& [key, tensor] : dict) {
        // Touch every byte the view covers: a storage shorter than its view would be read here.
        const torch::Tensor c = tensor.contiguous();
        const auto* p = static_cast<const std::uint8_t*>(c.data_ptr());
        volatile std::uint64_t sum = 0;
        for (std::size_t i = 0; i < c.nbytes(); ++i) sum = sum + p[i];
        if (tensor.is_floating_point()) GMF_FUZZ_CHECK(torch::isfinite(tensor).all().item<bool>());
    }
    return 0;
}
