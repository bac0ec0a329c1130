// SPDX-License-Identifier: MIT
// Writes the seed corpus of fuzz_checkpoint: small dicts of tensors as torch::pickle_save writes
// them (the layout of torch.save and of gmf's checkpoints), one per dtype and shape kind.
#include <torch/torch.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

namespace fs = std::filesystem;

namespace {

void put(const fs::path& dir, const std::string& name, const c10::Dict<std::string, torch::Tensor>& d) {
    fs::create_directories(dir);
    const std::vector<char> bytes = torch::pickle_save(torch::IValue(d));
    std::ofstream(dir / name, std::ios::binary).write(bytes.data(), static_cast<long>(bytes.size()));
}

}  // namespace

int main(int argc, char** argv) {
    if (argc != 2) {
        std::cerr << "usage: fuzz_make_checkpoint_seeds OUTDIR\n";
        return 2;
    }
    const fs::path out = fs::path(argv[1]) / "checkpoint";
    torch::manual_seed(0);
    c10::Dict<std::string, torch::Tensor> weights;
    weights.insert("encoder.weight", torch::randn({4, 3}));
    weights.insert("encoder.bias", torch::randn({4}));
    weights.insert("bn.num_batches_tracked", torch::tensor(7, torch::kInt64));
    put(out, "float32.pt", weights);
    c10::Dict<std::string, torch::Tensor> mixed;
    mixed.insert("half", torch::randn({2, 2}).to(torch::kFloat16));
    mixed.insert("bytes", torch::arange(10, torch::kUInt8));
    mixed.insert("view", torch::randn({3, 4}).t());  // a non-contiguous view of its storage
    mixed.insert("empty", torch::empty({0, 3}));
    put(out, "mixed.pt", mixed);
    return 0;
}
