// SPDX-License-Identifier: MIT
#include "bench_common.hpp"

#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "gmf/models/backbones/dgr.hpp"

namespace gmf::bench {

using namespace gmf::models;
namespace fs = std::filesystem;

namespace {

fs::path shared_dir() {
    const char* env = std::getenv("GMF_SHARED_DIR");
    return env ? fs::path(env) : fs::path(GMF_SHARED_DIR);
}

}  // namespace

BenchSet recipe_set(int64_t batch, int64_t n, uint64_t seed) {
    torch::manual_seed(seed);
    const torch::Tensor src = torch::rand({batch, n, 3}) * 3;
    const torch::Tensor R = std::get<0>(torch::linalg::qr(torch::randn({3, 3})));
    const torch::Tensor t = torch::rand({3}) * 2 - 1;
    const torch::Tensor outliers = (torch::rand({batch, n, 3}) * 3).matmul(R.t()) + t;
    const torch::Tensor inlier = torch::rand({batch, n}) < 0.1;
    const torch::Tensor moved = src.matmul(R.t()) + t + 0.01 * torch::randn({batch, n, 3});
    BenchSet s;
    s.src = src;
    s.tgt = torch::where(inlier.unsqueeze(-1), moved, outliers);
    s.corr = BackboneInput::from_points(s.src, s.tgt).corr;
    s.labels = inlier.to(torch::kFloat32);
    torch::Tensor T = torch::eye(4);
    T.index_put_({torch::indexing::Slice(0, 3), torch::indexing::Slice(0, 3)}, R);
    T.index_put_({torch::indexing::Slice(0, 3), 3}, t);
    s.T_gt = T.unsqueeze(0).repeat({batch, 1, 1});
    return s;
}

torch::Tensor dict_get(const TensorDict& d, const std::string& key, const std::string& path) {
    for (const auto& [k, v] : d) {
        if (k == key) return v;
    }
    throw std::runtime_error(path + ": no key " + key);
}

BenchSet bench_set(int64_t n) {
    if (const char* dir = std::getenv("GMF_BENCH_INPUTS")) {
        const fs::path path = fs::path(dir) / ("case_n" + std::to_string(n) + ".pt");
        if (fs::exists(path)) {
            const TensorDict d = read_tensor_dict(path);
            BenchSet s;
            s.src = dict_get(d, "src_keypts", path.string());
            s.tgt = dict_get(d, "tgt_keypts", path.string());
            s.corr = dict_get(d, "corr_pos", path.string());
            s.labels = dict_get(d, "gt_labels", path.string()).to(torch::kFloat32);
            return s;
        }
    }
    return recipe_set(1, n, 1000 + static_cast<uint64_t>(n));
}

BackboneInput bench_input(const BenchSet& s) {
    BackboneInput in;
    in.src = s.src;
    in.tgt = s.tgt;
    in.corr = s.corr;
    return in;
}

PointDSC pointdsc_model(PointDSCEvaluation evaluation) {
    PointDSC model(PointDSCOptions().evaluation(evaluation));
    const fs::path weights = shared_dir() / "data/reference/pointdsc_3dmatch/weights.pt";
    if (fs::exists(weights)) load_state_dict(*model, weights);
    return model;
}

std::shared_ptr<Backbone> bench_backbone(const std::string& config) {
    torch::manual_seed(0);
    if (config == "pointdsc-tiled") return pointdsc_model(PointDSCEvaluation::kTiled).ptr();
    if (config == "pointdsc-dense") return pointdsc_model(PointDSCEvaluation::kDense).ptr();
    if (config == "pointdsc" || config == "pointdsc-bce") {
        return pointdsc_model(PointDSCEvaluation::kAuto).ptr();
    }
    if (config == "pointdsc-dense-attention" || config == "pointdsc-bce-dense-attention") {
        PointDSC model = pointdsc_model(PointDSCEvaluation::kAuto);
        model->options.sparse_training(false);
        return model.ptr();
    }
    if (config == "dgr") return std::make_shared<DGRImpl>(DGROptions::from_config({}));
    return make_backbone(config);
}

std::string infer_name(const std::string& config, int64_t n) {
    return "infer/" + config + "/n:" + std::to_string(n);
}

std::string train_name(const std::string& config, int64_t batch, int64_t n) {
    return "train/" + config + "/batch:" + std::to_string(batch) + "/n:" + std::to_string(n);
}

std::vector<std::string> parse_list(const std::string& list) {
    std::vector<std::string> out;
    std::stringstream ss(list);
    for (std::string item; std::getline(ss, item, ',');) {
        if (!item.empty()) out.push_back(item);
    }
    return out;
}

std::vector<int64_t> parse_sizes(const std::string& list) {
    std::vector<int64_t> out;
    for (const std::string& s : parse_list(list)) out.push_back(std::stoll(s));
    return out;
}

std::string flag_value(int argc, char** argv, const std::string& name, const std::string& def) {
    const std::string prefix = "--" + name + "=";
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a.rfind(prefix, 0) == 0) return a.substr(prefix.size());
    }
    return def;
}

bool has_flag(int argc, char** argv, const std::string& name) {
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--" + name || a.rfind("--" + name + "=", 0) == 0) return true;
    }
    return false;
}

}  // namespace gmf::bench
