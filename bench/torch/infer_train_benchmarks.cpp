// SPDX-License-Identifier: MIT
// The plain Google Benchmark mode: infer/<model>/n:<N> times test-time inference (network + the
// backbone's own solver) and reports the process's peak RSS, train/<model>/batch:<B>/n:<N> one
// optimiser step as `gmf train` takes it. --table runs each of them alone in a child process,
// because the peak RSS (VmHWM) is per process.
#include <benchmark/benchmark.h>

#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "bench_common.hpp"
#include "gmf/models/backbones/dgr.hpp"
#include "gmf/training/losses.hpp"
#include "gmf/training/trainer.hpp"
#include "modes.hpp"

namespace gmf::bench {

using namespace gmf::models;

namespace {

const std::vector<int64_t> kSizes = {1000, 5000, 20000, 50000};

int64_t proc_status_kib(const std::string& field) {
    std::ifstream in("/proc/self/status");
    for (std::string line; std::getline(in, line);) {
        if (line.rfind(field + ":", 0) == 0) return std::stoll(line.substr(field.size() + 1));
    }
    return -1;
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
        f->beta_density =
            (m->compatibility(f->input) > 0).to(torch::kFloat64).mean().item<double>();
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
                                ? f.model->training_transform(f.input, out)
                                : torch::Tensor();
    const gmf::training::LossTerms terms =
        gmf::training::compute_losses(out, T, f.input, f.labels, f.losses, f.model_name, f.T_gt,
                                      f.model->training_weight_sum(out));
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
            benchmark::RegisterBenchmark(train_name(config, batch, n).c_str(),
                                         [config, batch = batch, n = n](benchmark::State& s) {
                                             BM_TrainStep(s, config, batch, n);
                                         })
                ->Unit(benchmark::kMillisecond)
                ->UseRealTime()
                ->MeasureProcessCPUTime();
        }
    }
}

}  // namespace

int run_benchmarks(int argc, char** argv) {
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

}  // namespace gmf::bench
