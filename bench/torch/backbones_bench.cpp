// SPDX-License-Identifier: MIT
// Backbone benchmark (issue 3 item 8): test-time inference (network + the backbone's own solver)
// of every backbone at N = 1000 … 50 000 with the peak RSS of its process, and one training step
// (forward + loss + backward + optimiser step) at N = 1000, batch 16, on 2 threads.
//
// Configurations ("models"):
//   pointdsc-tiled   PointDSC, row tiles + exact sparse attention (the CPU inference form)
//   pointdsc-dense   PointDSC in the reference's dense form (every N×N matrix materialised)
//   pointcn          GMF's 3DRegNet (PointDSC's network without NonLocal, context norm) + wSVD
//   3dregnet         the original 3DRegNet with its regression head's pose
//   dgr              DGR: 6-D sparse ResUNetBN2C (236 M parameters) + weighted Procrustes and the
//                    safeguard (RANSAC when Σw < max(200, 0.05·N))
// Training steps: the same names (pointdsc = its default BCE + SM loss, as the trainer runs it:
// the NonLocal attention through the exact sparse Function, PointDSCOptions::sparse_training)
// plus pointdsc-bce (BCE + Adam lr 1e-4 without weight decay: exactly the step
// scripts/pointdsc_reference_bench.py --train-step times), and both again with the dense N×N
// attention as the reference trains (pointdsc-dense-attention, pointdsc-bce-dense-attention).
//
//   gmf_torch_bench --table [--models=pointdsc-tiled,pointdsc-dense,pointcn,3dregnet,dgr]
//                   [--sizes=1000,5000,20000,50000] [--dense-sizes=1000,5000]
//                   [--dgr-sizes=1000,5000,20000,50000] [--repetitions=3] [--threads=2]
//                   [--train=pointdsc,pointdsc-bce,pointcn,3dregnet,dgr | --no-train] [--json]
//                   [--train-shapes=16x1000,4x500]   (batch × N of the training steps)
//       runs every configuration in its own process (peak RSS is per process: VmHWM) and
//       prints a markdown table (or one JSON line per row). N >= 20 000 runs once per process.
//       The children run with OMP_WAIT_POLICY=passive unless it is set (see run_table).
//   gmf_torch_bench --compare=CASE.pt
//       runs both PointDSC forms on a case written by scripts/pointdsc_reference_bench.py --save
//       and prints their differences to its outputs.
//   gmf_torch_bench --breakdown=N       PointDSC's tiled form, stage by stage.
//   gmf_torch_bench --gmf-timing[=1000,5000] [--repetitions=5]
//       GMF's cost like the paper's Table 1 (issue 4 item 8): the image encoder, Fusion-1, one
//       LCPE, one Fusion-2, PointDSC's feature network and the full forward with and without GMF,
//       two 160×120 images, wall ms (medians).
//   gmf_torch_bench [--benchmark_* flags]   plain Google Benchmark (infer/<model>/n:<N>,
//                                           train/<model>/batch:<B>/n:<N>, B × N = 16 × 1000
//                                           or 4 × 500).
//
// Inputs: $GMF_BENCH_INPUTS/case_n<N>.pt when set (the reference script's --write-inputs, so both
// sides see the same sets), else the parity fixture's recipe drawn with torch's generator.
// Weights: PointDSC loads the parity fixture's (../shared/data/reference/pointdsc_3dmatch/
// weights.pt, or under $GMF_SHARED_DIR) when present; the other backbones have no reference
// weights here and are initialised as their references do, after torch::manual_seed(0). Their
// test-time cost does not depend on the weights' values except DGR's solver branch (Procrustes
// or the RANSAC safeguard), which is reported (`safeguard` counter).
#include <benchmark/benchmark.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "gmf/models/backbone.hpp"
#include "gmf/models/backbones/dgr.hpp"
#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/nn/geometry.hpp"
#include "gmf/models/state_dict.hpp"
#include "gmf/training/gmf_timing.hpp"
#include "gmf/training/losses.hpp"
#include "gmf/training/train_transform.hpp"
#include "gmf/training/trainer.hpp"

namespace {

using namespace gmf::models;
namespace fs = std::filesystem;

const std::vector<std::string> kInferConfigs = {"pointdsc-tiled", "pointdsc-dense", "pointcn",
                                                "3dregnet", "dgr"};
const std::vector<std::string> kTrainConfigs = {"pointdsc",
                                                "pointdsc-bce",
                                                "pointdsc-dense-attention",
                                                "pointdsc-bce-dense-attention",
                                                "pointcn",
                                                "3dregnet",
                                                "dgr"};
const std::vector<std::pair<int64_t, int64_t>> kTrainShapes = {{16, 1000}, {4, 500}};
const std::vector<int64_t> kSizes = {1000, 5000, 20000, 50000};

fs::path shared_dir() {
    const char* env = std::getenv("GMF_SHARED_DIR");
    return env ? fs::path(env) : fs::path(GMF_SHARED_DIR);
}

int64_t proc_status_kib(const std::string& field) {
    std::ifstream in("/proc/self/status");
    for (std::string line; std::getline(in, line);) {
        if (line.rfind(field + ":", 0) == 0) return std::stoll(line.substr(field.size() + 1));
    }
    return -1;
}

struct BenchSet {
    torch::Tensor src, tgt, corr;  // [B, N, 3], [B, N, 3], [B, N, 6]
    torch::Tensor labels;          // [B, N] float ground-truth inlier mask (the recipe's)
    torch::Tensor T_gt;            // [B, 4, 4] the recipe's motion (DGR's Procrustes loss)
};

// The parity fixture's recipe (its README) at any N: a 3 m cube, a random rigid motion, 10 %
// inliers with 1 cm noise, the outliers uniform in the moved cube.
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

// A backbone by configuration name. `dgr` is built from backbones/dgr.hpp directly, as
// make_backbone's factory would (DGROptions::from_config), so the bench does not depend on its
// registration in backbone.cpp.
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

int64_t parameter_count(torch::nn::Module& m) {
    int64_t count = 0;
    for (const auto& p : m.parameters()) count += p.numel();
    return count;
}

// Model and input are built once per process: Google Benchmark calls a benchmark function
// several times (iteration-count trials, repetitions), and DGR's construction alone takes ~13 s.
struct InferFixture {
    std::shared_ptr<Backbone> model;
    BackboneInput input;
    std::map<std::string, double> counters;
    int64_t rss_before_kib = 0;
};

InferFixture& infer_fixture(const std::string& config, int64_t n) {
    static std::map<std::string, std::unique_ptr<InferFixture>> cache;
    std::unique_ptr<InferFixture>& f = cache[config + "/" + std::to_string(n)];
    if (f) return *f;
    f = std::make_unique<InferFixture>();
    f->input = bench_input(bench_set(n));
    f->model = bench_backbone(config);
    f->model->module().eval();
    f->counters["params_M"] = static_cast<double>(parameter_count(f->model->module())) / 1e6;
    torch::NoGradGuard no_grad;
    f->rss_before_kib = proc_status_kib("VmRSS");
    // Warm-up (thread pools, allocator, caches), which also records what the run did.
    if (auto* p = dynamic_cast<PointDSCImpl*>(f->model.get())) {
        const PointDSCInference warm = p->infer_detailed(f->input);
        if (warm.graph) {
            f->counters["beta_density"] = warm.graph->density();
            f->counters["beta_MiB"] = static_cast<double>(warm.graph->stored_bytes()) / (1 << 20);
        }
    } else if (auto* d = dynamic_cast<DGRImpl*>(f->model.get())) {
        const DGRForward fw = d->forward_detailed(f->input);
        const std::vector<DGRSolution> sol = d->solve(f->input, fw.logits);
        f->counters["voxels"] = static_cast<double>(fw.num_voxels);
        f->counters["safeguard"] = sol[0].used_safeguard ? 1 : 0;
        f->counters["weight_sum"] = sol[0].weight_sum;
    } else {
        const BackboneOutput warm = f->model->infer(f->input);
        benchmark::DoNotOptimize(warm.T_tgt_src.data_ptr());
    }
    return *f;
}

void BM_Infer(benchmark::State& state, const std::string& config, int64_t n) {
    InferFixture& f = infer_fixture(config, n);
    torch::NoGradGuard no_grad;
    for (auto _ : state) {
        BackboneOutput out = f.model->infer(f.input);
        benchmark::DoNotOptimize(out.T_tgt_src.data_ptr());
    }
    for (const auto& [k, v] : f.counters) state.counters[k] = v;
    state.counters["rss_before_MiB"] = static_cast<double>(f.rss_before_kib) / 1024;
    state.counters["peak_rss_MiB"] = static_cast<double>(proc_status_kib("VmHWM")) / 1024;
    state.SetLabel(config);
}

// One optimiser step as `gmf train` takes it (trainer.cpp): the backbone's default losses
// (LossWeights::for_model) and optimiser (TrainOptions::for_model: Adam lr 1e-4 wd 1e-6, DGR SGD
// lr 0.1 momentum 0.8 wd 1e-4), the transform of the transformation loss only when it is
// weighted. pointdsc-bce: BCE and Adam(lr 1e-4), the reference script's step.
struct TrainFixture {
    std::shared_ptr<Backbone> model;
    BackboneInput input;
    torch::Tensor labels, T_gt;
    gmf::training::LossWeights losses;
    std::string model_name;
    std::unique_ptr<torch::optim::Optimizer> optimizer;
    bool warmed = false;
    double beta_density = -1;  // PointDSC: the fraction of β > 0 of the set
};

TrainFixture& train_fixture(const std::string& config, int64_t batch, int64_t n) {
    static std::map<std::string, std::unique_ptr<TrainFixture>> cache;
    std::unique_ptr<TrainFixture>& f =
        cache[config + "/" + std::to_string(batch) + "/" + std::to_string(n)];
    if (f) return *f;
    f = std::make_unique<TrainFixture>();
    const BenchSet set = recipe_set(batch, n, 77);
    f->input = bench_input(set);
    f->labels = set.labels;
    f->T_gt = set.T_gt;
    f->model = bench_backbone(config);
    f->model->module().train();
    const bool reference_step =
        config == "pointdsc-bce" || config == "pointdsc-bce-dense-attention";
    const bool pointdsc = config.rfind("pointdsc", 0) == 0;
    f->model_name = pointdsc ? "pointdsc" : config;
    if (auto* m = dynamic_cast<PointDSCImpl*>(f->model.get())) {
        f->beta_density = (m->compatibility(f->input) > 0).to(torch::kFloat64).mean().item<double>();
    }
    gmf::training::TrainOptions o = gmf::training::TrainOptions::for_model(f->model_name);
    f->losses = o.losses;
    std::vector<torch::Tensor> params;
    for (const auto& p : f->model->module().parameters()) {
        if (p.requires_grad()) params.push_back(p);  // PointDSC's σ_d is a frozen parameter
    }
    if (reference_step) {
        f->losses.spectral_matching = 0.0;
        f->optimizer =
            std::make_unique<torch::optim::Adam>(params, torch::optim::AdamOptions(1e-4));
    } else if (o.optimizer == "sgd") {
        f->optimizer =
            std::make_unique<torch::optim::SGD>(params, torch::optim::SGDOptions(o.learning_rate)
                                                            .momentum(o.momentum)
                                                            .weight_decay(o.weight_decay));
    } else {
        f->optimizer = std::make_unique<torch::optim::Adam>(
            params, torch::optim::AdamOptions(o.learning_rate).weight_decay(o.weight_decay));
    }
    return *f;
}

double train_step(TrainFixture& f) {
    f.optimizer->zero_grad();
    const BackboneOutput out = f.model->forward(f.input);
    const torch::Tensor T = f.losses.transformation > 0
                                ? gmf::training::training_transform(*f.model, f.input, out)
                                : torch::Tensor();
    const gmf::training::LossTerms terms =
        gmf::training::compute_losses(out, T, f.input, f.labels, f.losses, f.model_name, f.T_gt,
                                      gmf::training::training_weight_sum(*f.model, out));
    terms.total.backward();
    f.optimizer->step();
    return terms.total.item<double>();
}

void BM_TrainStep(benchmark::State& state, const std::string& config, int64_t batch, int64_t n) {
    TrainFixture& f = train_fixture(config, batch, n);
    if (!f.warmed) {
        train_step(f);  // warm-up: optimiser state, allocator
        f.warmed = true;
    }
    double loss = 0;
    for (auto _ : state) loss = train_step(f);
    state.counters["loss"] = loss;
    if (f.beta_density >= 0) state.counters["beta_density"] = f.beta_density;
    state.counters["params_M"] = static_cast<double>(parameter_count(f.model->module())) / 1e6;
    state.counters["peak_rss_MiB"] = static_cast<double>(proc_status_kib("VmHWM")) / 1024;
    state.SetLabel(config);
}

std::string infer_name(const std::string& config, int64_t n) {
    return "infer/" + config + "/n:" + std::to_string(n);
}
std::string train_name(const std::string& config, int64_t batch = 16, int64_t n = 1000) {
    return "train/" + config + "/batch:" + std::to_string(batch) + "/n:" + std::to_string(n);
}

void register_benchmarks() {
    for (const std::string& config : kInferConfigs) {
        for (const int64_t n : kSizes) {
            benchmark::RegisterBenchmark(
                infer_name(config, n).c_str(),
                [config, n](benchmark::State& s) { BM_Infer(s, config, n); })
                ->Unit(benchmark::kMillisecond)
                ->UseRealTime()
                ->MeasureProcessCPUTime();
        }
    }
    for (const std::string& config : kTrainConfigs) {
        for (const auto& [batch, n] : kTrainShapes) {
            benchmark::RegisterBenchmark(
                train_name(config, batch, n).c_str(),
                [config, batch = batch, n = n](benchmark::State& s) {
                    BM_TrainStep(s, config, batch, n);
                })
                ->Unit(benchmark::kMillisecond)
                ->UseRealTime()
                ->MeasureProcessCPUTime();
        }
    }
}

// ---------------------------------------------------------------------------------------------
// --table: one process per configuration.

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

template <typename T>
bool contains(const std::vector<T>& v, const T& x) {
    return std::find(v.begin(), v.end(), x) != v.end();
}

struct TableRow {
    std::string name;
    double median_ms = -1, min_ms = -1, cpu_ms = -1, peak_rss_mib = -1;
    std::map<std::string, double> counters;  // the first repetition's, besides peak RSS
    int runs = 0;
    std::string error;        // why there are no times
    double load_before = -1;  // 1-minute load average when the child started (shared machine)
};

double load_average_1min() {
    std::ifstream in("/proc/loadavg");
    double load = -1;
    in >> load;
    return load;
}

// Runs one benchmark in a child process and reads its JSON report.
TableRow run_child(const std::string& exe, const std::string& name, int repetitions,
                   const std::string& threads) {
    const std::string cmd =
        "'" + exe + "' --threads=" + threads + " --benchmark_filter='^" + name +
        "/process_time/real_time$' --benchmark_repetitions=" + std::to_string(repetitions) +
        " --benchmark_format=json 2>/dev/null";
    TableRow row;
    row.name = name;
    row.load_before = load_average_1min();
    FILE* pipe = popen(cmd.c_str(), "r");
    if (!pipe) {
        row.error = "popen failed";
        return row;
    }
    std::string text;
    char buffer[4096];
    for (size_t got; (got = fread(buffer, 1, sizeof buffer, pipe)) > 0;) text.append(buffer, got);
    const int status = pclose(pipe);
    if (status != 0 || text.empty()) {
        row.error = WIFSIGNALED(status) ? "killed by signal " + std::to_string(WTERMSIG(status))
                                        : "exit status " + std::to_string(WEXITSTATUS(status));
        return row;
    }
    // Google Benchmark writes a counter's coefficient of variation as `NaN` when its mean is 0
    // (DGR's safeguard flag), which is not JSON; only aggregate rows have it, and they are unused.
    const std::regex not_json(R"(:\s*-?(nan|inf)\b)", std::regex::icase);
    text = std::regex_replace(text, not_json, ": null");
    const nlohmann::json report = nlohmann::json::parse(text, nullptr, false);
    if (report.is_discarded()) {
        row.error = "unreadable report";
        return row;
    }
    std::vector<double> times, cpu;
    const std::vector<std::string> known = {
        "name",        "run_name",         "run_type",
        "repetitions", "repetition_index", "threads",
        "iterations",  "real_time",        "cpu_time",
        "time_unit",   "family_index",     "per_family_instance_index",
        "label"};
    for (const auto& b : report["benchmarks"]) {
        if (b.value("run_type", "") != "iteration") continue;
        times.push_back(b["real_time"].get<double>());
        cpu.push_back(b["cpu_time"].get<double>());
        row.peak_rss_mib = std::max(row.peak_rss_mib, b.value("peak_rss_MiB", -1.0));
        if (row.counters.empty()) {
            for (const auto& [k, v] : b.items()) {
                if (v.is_number() && !contains(known, k) && k != "peak_rss_MiB") {
                    row.counters[k] = v.get<double>();
                }
            }
        }
    }
    if (times.empty()) {
        row.error = "no iterations reported";
        return row;
    }
    std::sort(times.begin(), times.end());
    std::sort(cpu.begin(), cpu.end());
    row.cpu_ms = cpu[cpu.size() / 2];
    row.runs = static_cast<int>(times.size());
    row.min_ms = times.front();
    row.median_ms = times[times.size() / 2];
    return row;
}

std::string form_of(const std::string& config) {
    if (config == "pointdsc-tiled") return "tiled";
    if (config == "pointdsc-dense" || config == "pointdsc-dense-attention" ||
        config == "pointdsc-bce-dense-attention") {
        return "dense";
    }
    if (config == "pointdsc" || config == "pointdsc-bce") return "sparse";  // sparse_training
    return "";
}

void print_row_json(const std::string& kind, const std::string& config, int64_t n,
                    const TableRow& r, const std::string& skipped, int64_t batch = 16) {
    nlohmann::json j = {{"config", kind},
                        {"model", config},
                        {"form", form_of(config)},
                        {"n", n},
                        {"median_ms", r.median_ms},
                        {"min_ms", r.min_ms},
                        {"runs", r.runs},
                        {"cpu_ms", r.cpu_ms},
                        {"peak_rss_MiB", r.peak_rss_mib},
                        {"load_before", r.load_before}};
    if (kind == "train_step") j["batch"] = batch;
    for (const auto& [k, v] : r.counters) j[k] = v;
    if (!r.error.empty()) j["error"] = r.error;
    if (!skipped.empty()) j["skipped"] = skipped;
    std::printf("%s\n", j.dump().c_str());
    std::fflush(stdout);
}

std::string notes_of(const TableRow& r) {
    std::ostringstream s;
    const auto get = [&](const std::string& k) {
        const auto it = r.counters.find(k);
        return it == r.counters.end() ? -1.0 : it->second;
    };
    if (get("beta_density") >= 0) {
        s << "β density " << std::to_string(get("beta_density")).substr(0, 6) << ", β stored "
          << static_cast<int64_t>(get("beta_MiB")) << " MiB";
    }
    if (get("voxels") >= 0) {
        s << static_cast<int64_t>(get("voxels")) << " 6-D voxels, "
          << (get("safeguard") > 0 ? "safeguard (RANSAC)" : "weighted Procrustes") << ", Σw "
          << static_cast<int64_t>(get("weight_sum"));
    }
    if (get("loss") >= 0) s << "loss " << get("loss");
    if (get("beta_density") >= 0 && get("loss") >= 0) {
        s << ", β density " << std::to_string(get("beta_density")).substr(0, 6);
    }
    return s.str();
}

int run_table(int argc, char** argv) {
    const std::string exe = fs::read_symlink("/proc/self/exe").string();
    const auto models = parse_list(
        flag_value(argc, argv, "models", "pointdsc-tiled,pointdsc-dense,pointcn,3dregnet,dgr"));
    const auto sizes = parse_sizes(flag_value(argc, argv, "sizes", "1000,5000,20000,50000"));
    const auto dense_sizes = parse_sizes(flag_value(argc, argv, "dense-sizes", "1000,5000"));
    const auto dgr_sizes =
        parse_sizes(flag_value(argc, argv, "dgr-sizes", "1000,5000,20000,50000"));
    const auto train = has_flag(argc, argv, "no-train")
                           ? std::vector<std::string>{}
                           : parse_list(flag_value(argc, argv, "train",
                                                   "pointdsc,pointdsc-bce,pointcn,3dregnet,dgr"));
    std::vector<std::pair<int64_t, int64_t>> train_shapes;
    for (const std::string& shape : parse_list(flag_value(argc, argv, "train-shapes", "16x1000"))) {
        const auto x = shape.find('x');
        const std::pair<int64_t, int64_t> bn =
            x == std::string::npos ? std::pair<int64_t, int64_t>{-1, -1}
                                   : std::pair<int64_t, int64_t>{std::stoll(shape.substr(0, x)),
                                                                 std::stoll(shape.substr(x + 1))};
        if (!contains(kTrainShapes, bn)) {
            std::fprintf(stderr, "gmf_torch_bench: --train-shapes: %s is not 16x1000 or 4x500\n",
                         shape.c_str());
            return 2;
        }
        train_shapes.push_back(bn);
    }
    const int repetitions = std::stoi(flag_value(argc, argv, "repetitions", "3"));
    const std::string threads = flag_value(argc, argv, "threads", "2");
    const bool json = has_flag(argc, argv, "json");
    // libgomp's idle threads spin by default; on a shared 2-core VM the spinning threads are
    // preempted and a 15 ms forward takes 50–700 ms. The children inherit this unless the caller
    // chose a policy (libgomp reads it at load time, so it must be set before they start).
    setenv("OMP_WAIT_POLICY", "passive", /*overwrite=*/0);
    for (const std::string& m : models) {
        if (!contains(kInferConfigs, m)) {
            std::fprintf(stderr, "gmf_torch_bench: --models: unknown model %s\n", m.c_str());
            return 2;
        }
    }
    for (const std::string& m : train) {
        if (!contains(kTrainConfigs, m)) {
            std::fprintf(stderr, "gmf_torch_bench: --train: unknown model %s\n", m.c_str());
            return 2;
        }
    }
    if (!json) {
        std::printf("inference (network + solver), batch 1, %s threads\n\n", threads.c_str());
        std::printf(
            "| backbone | N | median ms | min ms | CPU ms | runs | peak RSS MiB | load | notes "
            "|\n");
        std::printf("|---|---|---|---|---|---|---|---|---|\n");
    }
    for (const std::string& config : models) {
        for (const int64_t n : sizes) {
            std::string skipped;
            if (config == "pointdsc-dense" && !contains(dense_sizes, n)) {
                // The reference form measured 8.2 GB at N = 20 000 (issue 3); N² makes that
                // ~50 GB at 50 000, and the VM has 23 GB shared by several people.
                skipped = "not run (--dense-sizes): N×N tensors, ~8 GB at 20 000, ~50 GB at 50 000";
            }
            if (config == "dgr" && !contains(dgr_sizes, n)) skipped = "not run (--dgr-sizes)";
            TableRow r;
            if (skipped.empty()) {
                // Slow configurations get one repetition.
                const int reps = n >= 20000 ? 1 : repetitions;
                r = run_child(exe, infer_name(config, n), reps, threads);
            }
            if (json) {
                print_row_json("infer", config, n, r, skipped);
                continue;
            }
            if (!skipped.empty() || !r.error.empty()) {
                std::printf("| %s | %ld | — | — | — | 0 | — | — | %s |\n", config.c_str(),
                            static_cast<long>(n),
                            skipped.empty() ? r.error.c_str() : skipped.c_str());
            } else {
                std::printf("| %s | %ld | %.1f | %.1f | %.1f | %d | %.0f | %.2f | %s |\n",
                            config.c_str(), static_cast<long>(n), r.median_ms, r.min_ms, r.cpu_ms,
                            r.runs, r.peak_rss_mib, r.load_before, notes_of(r).c_str());
            }
            std::fflush(stdout);
        }
    }
    if (!train.empty() && !json) {
        std::printf(
            "\ntraining step (forward + loss + backward + optimiser step), %s threads\n\n",
            threads.c_str());
        std::printf(
            "| backbone | batch × N | median ms | min ms | CPU ms | runs | peak RSS MiB | load | "
            "notes |\n");
        std::printf("|---|---|---|---|---|---|---|---|---|\n");
    }
    for (const auto& [batch, n] : train_shapes) {
        for (const std::string& config : train) {
            const TableRow r = run_child(exe, train_name(config, batch, n), repetitions, threads);
            if (json) {
                print_row_json("train_step", config, n, r, "", batch);
            } else if (!r.error.empty()) {
                std::printf("| %s | %ld × %ld | — | — | — | 0 | — | — | %s |\n", config.c_str(),
                            static_cast<long>(batch), static_cast<long>(n), r.error.c_str());
            } else {
                std::printf("| %s | %ld × %ld | %.1f | %.1f | %.1f | %d | %.0f | %.2f | %s |\n",
                            config.c_str(), static_cast<long>(batch), static_cast<long>(n),
                            r.median_ms, r.min_ms, r.cpu_ms, r.runs, r.peak_rss_mib,
                            r.load_before, notes_of(r).c_str());
            }
            std::fflush(stdout);
        }
    }
    return 0;
}

// --compare: both PointDSC forms against the reference script's outputs on its own input.
int run_compare(const std::string& path) {
    const TensorDict d = read_tensor_dict(path);
    const auto get = [&](const std::string& key) { return dict_get(d, key, path); };
    BenchSet s;
    s.src = get("src_keypts");
    s.tgt = get("tgt_keypts");
    s.corr = get("corr_pos");
    const BackboneInput in = bench_input(s);
    const torch::Tensor ref_features = get("corr_features");
    const torch::Tensor ref_logits = get("confidence_logits");
    const torch::Tensor ref_T = get("final_trans");
    const torch::Tensor ref_labels = get("final_labels");
    const torch::Tensor ref_seeds = std::get<0>(get("seeds").sort());
    torch::NoGradGuard no_grad;
    for (const bool tiled : {false, true}) {
        PointDSC model =
            pointdsc_model(tiled ? PointDSCEvaluation::kTiled : PointDSCEvaluation::kDense);
        model->eval();
        const PointDSCInference out = model->infer_detailed(in);
        const auto max_abs = [](const torch::Tensor& a, const torch::Tensor& b) {
            return (a.to(torch::kFloat64) - b.to(torch::kFloat64)).abs().max().item<double>();
        };
        const auto scale = [](const torch::Tensor& b) {
            return b.to(torch::kFloat64).abs().max().item<double>();
        };
        const SeedSolution& sol = out.sets[0];
        const torch::Tensor seeds = std::get<0>(sol.seeds.sort());
        const torch::Tensor labels = ref_labels.reshape({-1}).to(torch::kBool);
        std::printf(
            "%s vs reference (N = %ld): features max_abs %.3g (max|ref| %.3g, rel %.3g), logits "
            "max_abs %.3g (max|ref| %.3g, rel %.3g), final_trans max_abs %.3g, seeds same set: "
            "%s (%ld), labels identical: %s (%ld differ of %ld; %ld inliers)\n",
            tiled ? "tiled" : "dense", static_cast<long>(in.num_corr()),
            max_abs(out.features, ref_features), scale(ref_features),
            max_abs(out.features, ref_features) / scale(ref_features),
            max_abs(out.logits, ref_logits), scale(ref_logits),
            max_abs(out.logits, ref_logits) / scale(ref_logits),
            max_abs(sol.final_trans, ref_T.reshape({4, 4})),
            torch::equal(seeds, ref_seeds.reshape({-1})) ? "yes" : "NO",
            static_cast<long>(seeds.numel()),
            torch::equal(sol.initial_labels, labels) ? "yes" : "NO",
            static_cast<long>((sol.initial_labels != labels).sum().item<int64_t>()),
            static_cast<long>(labels.numel()), static_cast<long>(labels.sum().item<int64_t>()));
    }
    return 0;
}

// --breakdown=N: PointDSC's tiled form, stage by stage (wall and process CPU, ms).
int run_breakdown(int64_t n, int repetitions) {
    const BenchSet set = bench_set(n);
    const BackboneInput in = bench_input(set);
    PointDSC model = pointdsc_model(PointDSCEvaluation::kTiled);
    model->eval();
    torch::NoGradGuard no_grad;
    const auto cpu_ms = [] {
        timespec t{};
        clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
        return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
    };
    const auto wall_ms = [] {
        return std::chrono::duration<double, std::milli>(
                   std::chrono::steady_clock::now().time_since_epoch())
            .count();
    };
    std::printf("| stage (N = %ld, tiled) | wall ms | cpu ms |\n|---|---|---|\n",
                static_cast<long>(n));
    for (int rep = 0; rep <= repetitions; ++rep) {
        std::vector<std::pair<std::string, std::pair<double, double>>> rows;
        double w = wall_ms(), c = cpu_ms();
        const auto lap = [&](const std::string& name) {
            const double w1 = wall_ms(), c1 = cpu_ms();
            rows.push_back({name, {w1 - w, c1 - c}});
            w = w1;
            c = c1;
        };
        const CompatibilityGraph graph = model->compatibility_graph(in);
        lap("β graph (row tiles)");
        const torch::Tensor feat = model->encoder->forward(in.corr.permute({0, 2, 1}), graph);
        lap("encoder: 12 × (PointCN + tiled NonLocal)");
        const torch::Tensor logits = model->classification->forward(feat).squeeze(1);
        const torch::Tensor normed = torch::nn::functional::normalize(
            feat.permute({0, 2, 1}), torch::nn::functional::NormalizeFuncOptions().dim(-1));
        lap("head + normalise");
        const auto max_seeds = static_cast<int64_t>(static_cast<double>(n) * 0.1);
        const torch::Tensor seeds = pick_seeds_from_points(
            in.src[0], logits[0], model->options.solver().nms_radius, max_seeds);
        lap("NMS (row-wise)");
        const SeedSolverOptions& so = model->options.solver();
        const torch::Tensor knn = feature_knn(normed[0], seeds, so.k, so.tile_elements);
        lap("  solver: seeds' feature kNN");
        const torch::Tensor M = local_consistency(normed[0], in.src[0], in.tgt[0], knn,
                                                  model->sigma, model->sigma_spat);
        lap("  solver: local M (S × k × k)");
        const torch::Tensor eig = leading_eigenvector(M, so.num_iterations);
        lap("  solver: power iteration");
        const int64_t s = seeds.size(0);
        const torch::Tensor flat = knn.reshape({-1});
        const torch::Tensor hyp = weighted_procrustes(
            in.src[0].index_select(0, flat).view({s, so.k, 3}),
            in.tgt[0].index_select(0, flat).view({s, so.k, 3}), eig / (eig.sum(-1, true) + 1e-6));
        lap("  solver: weighted SVD per seed");
        const torch::Tensor refined = post_refinement(hyp[0], in.src[0], in.tgt[0],
                                                      so.refine_threshold, so.refine_iterations);
        lap("  solver: post-refinement");
        benchmark::DoNotOptimize(refined.data_ptr());
        const SeedSolution sol =
            solve_seeds(logits[0], normed[0], in.src[0], in.tgt[0], torch::Tensor(), model->sigma,
                        model->sigma_spat, model->options.solver());
        lap("whole solver (NMS again + kNN + SM + SVD + hypotheses + refine)");
        benchmark::DoNotOptimize(sol.final_trans.data_ptr());
        if (rep == 0) continue;  // warm-up
        for (const auto& [name, t] : rows) {
            std::printf("| %s | %.1f | %.1f |\n", name.c_str(), t.first, t.second);
        }
    }
    return 0;
}

// --gmf-timing: each GMF component on its own and the whole GMF-PointDSC forward against the plain
// one, on the same points (training/gmf_timing.hpp; `gmf experiment timing` does the same on a
// pair of the user's data). Random views: the cost does not depend on the pixels.
int run_gmf_timing(const std::vector<int64_t>& sizes, int repetitions) {
    const torch::Tensor src_image = torch::rand({1, 3, 120, 160});
    const torch::Tensor tgt_image = torch::rand({1, 3, 120, 160});
    gmf::training::GMFTimingOptions o;
    o.sizes = sizes;
    o.repetitions = repetitions;
    o.threads = 0;  // main() set them
    const auto r = gmf::training::time_gmf_components(
        [&](int64_t n) {
            BackboneInput in = bench_input(bench_set(n));
            in.src_image = src_image;
            in.tgt_image = tgt_image;
            return in;
        },
        o);
    std::printf("%s", gmf::training::gmf_timing_markdown(r).c_str());
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    const int threads = std::stoi(flag_value(argc, argv, "threads", "2"));
    if (has_flag(argc, argv, "table")) return run_table(argc, argv);
    at::set_num_threads(threads);
    if (has_flag(argc, argv, "compare")) return run_compare(flag_value(argc, argv, "compare", ""));
    if (has_flag(argc, argv, "gmf-timing")) {
        std::string sizes = flag_value(argc, argv, "gmf-timing", "1000,5000");
        if (sizes.empty()) sizes = "1000,5000";
        return run_gmf_timing(parse_sizes(sizes),
                              std::stoi(flag_value(argc, argv, "repetitions", "5")));
    }
    if (has_flag(argc, argv, "breakdown")) {
        return run_breakdown(std::stoll(flag_value(argc, argv, "breakdown", "5000")),
                             std::stoi(flag_value(argc, argv, "repetitions", "1")));
    }
    register_benchmarks();
    // Google Benchmark rejects flags it does not know: drop ours.
    std::vector<char*> args;
    for (int i = 0; i < argc; ++i) {
        if (std::string(argv[i]).rfind("--threads", 0) != 0) args.push_back(argv[i]);
    }
    int count = static_cast<int>(args.size());
    benchmark::Initialize(&count, args.data());
    if (benchmark::ReportUnrecognizedArguments(count, args.data())) return 1;
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
