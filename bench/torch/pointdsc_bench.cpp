// SPDX-License-Identifier: MIT
// PointDSC backbone benchmark (issue 3 item 8): the full inference (network + seed solver) in the
// dense reference form and in the tiled form at N = 1000 … 50 000, and one training step
// (forward + BCE backward + Adam) at N = 1000, batch 16, on 2 threads.
//
//   gmf_torch_bench --table [--sizes=1000,5000,20000,50000] [--dense-sizes=1000,5000]
//                   [--repetitions=3] [--threads=2] [--no-train] [--json]
//       runs every configuration in its own process (peak RSS is per process: VmHWM) and
//       prints a markdown table.
//   gmf_torch_bench --compare=CASE.pt
//       runs both forms on a case written by scripts/pointdsc_reference_bench.py --save and
//       prints the differences to its outputs.
//   gmf_torch_bench --breakdown=N       the tiled form's stages timed one by one.
//   gmf_torch_bench [--benchmark_* flags]       plain Google Benchmark.
//
// Inputs: $GMF_BENCH_INPUTS/case_n<N>.pt when set (the reference script's --write-inputs, so both
// sides see the same sets), else the parity fixture's recipe drawn with torch's generator.
// Weights: the parity fixture's (../shared/data/reference/pointdsc_3dmatch/weights.pt, or
// $GMF_SHARED_DIR) when present, else the reference initialisation.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/nn/geometry.hpp"
#include "gmf/models/state_dict.hpp"

namespace {

using namespace gmf::models;
namespace fs = std::filesystem;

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
    return s;
}

BenchSet bench_set(int64_t n) {
    if (const char* dir = std::getenv("GMF_BENCH_INPUTS")) {
        const fs::path path = fs::path(dir) / ("case_n" + std::to_string(n) + ".pt");
        if (fs::exists(path)) {
            const TensorDict d = read_tensor_dict(path);
            const auto get = [&](const std::string& key) {
                for (const auto& [k, v] : d) {
                    if (k == key) return v;
                }
                throw std::runtime_error(path.string() + ": no key " + key);
            };
            BenchSet s;
            s.src = get("src_keypts");
            s.tgt = get("tgt_keypts");
            s.corr = get("corr_pos");
            s.labels = get("gt_labels").to(torch::kFloat32);
            return s;
        }
    }
    return recipe_set(1, n, 1000 + static_cast<uint64_t>(n));
}

PointDSC bench_model(PointDSCEvaluation evaluation) {
    PointDSC model(PointDSCOptions().evaluation(evaluation));
    const fs::path weights = shared_dir() / "data/reference/pointdsc_3dmatch/weights.pt";
    if (fs::exists(weights)) load_state_dict(*model, weights);
    return model;
}

BackboneInput bench_input(const BenchSet& s) {
    BackboneInput in;
    in.src = s.src;
    in.tgt = s.tgt;
    in.corr = s.corr;
    return in;
}

void BM_PointDSCInfer(benchmark::State& state) {
    const bool tiled = state.range(0) != 0;
    const int64_t n = state.range(1);
    const BenchSet set = bench_set(n);
    const BackboneInput in = bench_input(set);
    PointDSC model = bench_model(tiled ? PointDSCEvaluation::kTiled : PointDSCEvaluation::kDense);
    model->eval();
    torch::NoGradGuard no_grad;
    const int64_t rss_before = proc_status_kib("VmRSS");
    PointDSCInference warm = model->infer_detailed(in);  // thread pools, allocator, caches
    if (warm.graph) {
        state.counters["beta_density"] = warm.graph->density();
        state.counters["beta_MiB"] = static_cast<double>(warm.graph->stored_bytes()) / (1 << 20);
    }
    state.counters["inliers"] =
        static_cast<double>(warm.sets[0].initial_labels.sum().item<int64_t>());
    warm = PointDSCInference();
    for (auto _ : state) {
        BackboneOutput out = model->infer(in);
        benchmark::DoNotOptimize(out.T_tgt_src.data_ptr());
    }
    state.counters["rss_before_MiB"] = static_cast<double>(rss_before) / 1024;
    state.counters["peak_rss_MiB"] = static_cast<double>(proc_status_kib("VmHWM")) / 1024;
    state.SetLabel(tiled ? "tiled" : "dense");
}
// The dense form stops at N = 20 000 (~10 GB); N = 50 000 would need ~60 GB.
void pointdsc_infer_args(benchmark::internal::Benchmark* b) {
    for (const int64_t tiled : {0, 1}) {
        for (const int64_t n : {1000, 5000, 20000, 50000}) {
            if (tiled != 0 || n <= 20000) b->Args({tiled, n});
        }
    }
}
BENCHMARK(BM_PointDSCInfer)
    ->ArgNames({"tiled", "n"})
    ->Apply(pointdsc_infer_args)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

// forward (dense, autograd) + BCE on the inlier labels + backward + Adam, batch 16 × N 1000.
void BM_PointDSCTrainStep(benchmark::State& state) {
    const int64_t batch = state.range(0);
    const int64_t n = state.range(1);
    const BenchSet set = recipe_set(batch, n, 77);
    const BackboneInput in = bench_input(set);
    PointDSC model = bench_model(PointDSCEvaluation::kAuto);
    model->train();
    torch::optim::Adam adam(model->parameters(), torch::optim::AdamOptions(1e-4));
    const auto step = [&] {
        adam.zero_grad();
        const BackboneOutput out = model->forward(in);
        const torch::Tensor loss = torch::binary_cross_entropy_with_logits(out.logits, set.labels);
        loss.backward();
        adam.step();
        return loss.item<double>();
    };
    step();  // warm-up
    double loss = 0;
    for (auto _ : state) loss = step();
    state.counters["loss"] = loss;
    state.counters["peak_rss_MiB"] = static_cast<double>(proc_status_kib("VmHWM")) / 1024;
}
BENCHMARK(BM_PointDSCTrainStep)
    ->ArgNames({"batch", "n"})
    ->Args({16, 1000})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MeasureProcessCPUTime();

// ---------------------------------------------------------------------------------------------
// --table: one process per configuration.

std::vector<int64_t> parse_sizes(const std::string& list) {
    std::vector<int64_t> out;
    std::stringstream ss(list);
    for (std::string item; std::getline(ss, item, ',');) {
        if (!item.empty()) out.push_back(std::stoll(item));
    }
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

struct TableRow {
    std::string name;
    double median_ms = -1, min_ms = -1, cpu_ms = -1;
    double peak_rss_mib = -1, density = -1, beta_mib = -1;
    int runs = 0;
};

// Runs one benchmark in a child process and reads its JSON report.
TableRow run_child(const std::string& exe, const std::string& name, int repetitions,
                   const std::string& threads) {
    const std::string cmd = "'" + exe + "' --threads=" + threads + " --benchmark_filter='^" + name +
                            "$' --benchmark_repetitions=" + std::to_string(repetitions) +
                            " --benchmark_format=json 2>/dev/null";
    TableRow row;
    row.name = name;
    FILE* pipe = popen(cmd.c_str(), "r");
    if (!pipe) return row;
    std::string text;
    char buffer[4096];
    for (size_t got; (got = fread(buffer, 1, sizeof buffer, pipe)) > 0;) text.append(buffer, got);
    if (pclose(pipe) != 0 || text.empty()) return row;
    const nlohmann::json report = nlohmann::json::parse(text, nullptr, false);
    if (report.is_discarded()) return row;
    std::vector<double> times, cpu;
    for (const auto& b : report["benchmarks"]) {
        if (b.value("run_type", "") != "iteration") continue;
        times.push_back(b["real_time"].get<double>());
        cpu.push_back(b["cpu_time"].get<double>());
        row.peak_rss_mib = std::max(row.peak_rss_mib, b.value("peak_rss_MiB", -1.0));
        row.density = b.value("beta_density", -1.0);
        row.beta_mib = b.value("beta_MiB", -1.0);
    }
    if (times.empty()) return row;
    std::sort(times.begin(), times.end());
    std::sort(cpu.begin(), cpu.end());
    row.cpu_ms = cpu[cpu.size() / 2];
    row.runs = static_cast<int>(times.size());
    row.min_ms = times.front();
    row.median_ms = times[times.size() / 2];
    return row;
}

void print_row_json(const std::string& config, int64_t n, const std::string& form,
                    const TableRow& r) {
    nlohmann::json j = {{"config", config},   {"n", n},
                        {"form", form},       {"median_ms", r.median_ms},
                        {"min_ms", r.min_ms}, {"runs", r.runs},
                        {"cpu_ms", r.cpu_ms}, {"peak_rss_MiB", r.peak_rss_mib}};
    if (r.density >= 0) j["beta_density"] = r.density;
    if (r.beta_mib >= 0) j["beta_MiB"] = r.beta_mib;
    std::printf("%s\n", j.dump().c_str());
    std::fflush(stdout);
}

int run_table(int argc, char** argv) {
    const std::string exe = fs::read_symlink("/proc/self/exe").string();
    const auto sizes = parse_sizes(flag_value(argc, argv, "sizes", "1000,5000,20000,50000"));
    const auto dense_sizes = parse_sizes(flag_value(argc, argv, "dense-sizes", "1000,5000"));
    const int repetitions = std::stoi(flag_value(argc, argv, "repetitions", "3"));
    const std::string threads = flag_value(argc, argv, "threads", "2");
    const bool json = has_flag(argc, argv, "json");
    if (!json) {
        std::printf(
            "| N | form | median ms | min ms | runs | peak RSS MiB | β density | β stored MiB |\n");
        std::printf("|---|---|---|---|---|---|---|---|\n");
    }
    for (const int64_t n : sizes) {
        for (const bool tiled : {false, true}) {
            if (!tiled &&
                std::find(dense_sizes.begin(), dense_sizes.end(), n) == dense_sizes.end()) {
                continue;
            }
            const std::string name = "BM_PointDSCInfer/tiled:" + std::to_string(tiled ? 1 : 0) +
                                     "/n:" + std::to_string(n) + "/process_time/real_time";
            // Slow configurations get fewer repetitions.
            const int reps = n >= 20000 ? 1 : repetitions;
            const TableRow r = run_child(exe, name, reps, threads);
            const std::string form = tiled ? "tiled" : "dense";
            if (json) {
                print_row_json("infer", n, form, r);
                continue;
            }
            std::printf(
                "| %ld | %s | %.1f | %.1f | %d | %.0f | %s | %s |\n", static_cast<long>(n),
                form.c_str(), r.median_ms, r.min_ms, r.runs, r.peak_rss_mib,
                r.density >= 0 ? std::to_string(r.density).substr(0, 6).c_str() : "",
                r.beta_mib >= 0 ? std::to_string(static_cast<int64_t>(r.beta_mib)).c_str() : "");
            std::fflush(stdout);
        }
    }
    if (!has_flag(argc, argv, "no-train")) {
        const TableRow r =
            run_child(exe, "BM_PointDSCTrainStep/batch:16/n:1000/process_time/real_time",
                      repetitions, threads);
        if (json) {
            print_row_json("train_step", 1000, "dense", r);
        } else {
            std::printf(
                "\n| train step (fwd + BCE bwd + Adam), batch 16 × N 1000 | median ms %.1f | "
                "min ms %.1f | runs %d | peak RSS MiB %.0f |\n",
                r.median_ms, r.min_ms, r.runs, r.peak_rss_mib);
        }
    }
    return 0;
}

// --compare: both forms against the reference script's outputs on its own input.
int run_compare(const std::string& path) {
    const TensorDict d = read_tensor_dict(path);
    const auto get = [&](const std::string& key) {
        for (const auto& [k, v] : d) {
            if (k == key) return v;
        }
        throw std::runtime_error(path + ": no key " + key);
    };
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
            bench_model(tiled ? PointDSCEvaluation::kTiled : PointDSCEvaluation::kDense);
        model->eval();
        const PointDSCInference out = model->infer_detailed(in);
        const auto rel = [](const torch::Tensor& a, const torch::Tensor& b) {
            return ((a.to(torch::kFloat64) - b.to(torch::kFloat64)).abs().max() /
                    b.to(torch::kFloat64).abs().max())
                .item<double>();
        };
        const SeedSolution& sol = out.sets[0];
        std::printf(
            "%s vs reference (N = %ld): features %.3g, logits %.3g (max_abs/max|ref|), "
            "final_trans max_abs %.3g, seeds same set: %s, labels identical: %s\n",
            tiled ? "tiled" : "dense", static_cast<long>(in.num_corr()),
            rel(out.features, ref_features), rel(out.logits, ref_logits),
            (sol.final_trans - ref_T.reshape({4, 4})).abs().max().item<double>(),
            torch::equal(std::get<0>(sol.seeds.sort()), ref_seeds.reshape({-1})) ? "yes" : "NO",
            torch::equal(sol.initial_labels, ref_labels.reshape({-1}).to(torch::kBool)) ? "yes"
                                                                                        : "NO");
    }
    return 0;
}

// --breakdown=N: the tiled form's stages, timed one by one (wall and process CPU, ms).
int run_breakdown(int64_t n, int repetitions) {
    const BenchSet set = bench_set(n);
    const BackboneInput in = bench_input(set);
    PointDSC model = bench_model(PointDSCEvaluation::kTiled);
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

}  // namespace

int main(int argc, char** argv) {
    const int threads = std::stoi(flag_value(argc, argv, "threads", "2"));
    if (has_flag(argc, argv, "table")) return run_table(argc, argv);
    at::set_num_threads(threads);
    if (has_flag(argc, argv, "compare")) return run_compare(flag_value(argc, argv, "compare", ""));
    if (has_flag(argc, argv, "breakdown")) {
        return run_breakdown(std::stoll(flag_value(argc, argv, "breakdown", "5000")),
                             std::stoi(flag_value(argc, argv, "repetitions", "1")));
    }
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
