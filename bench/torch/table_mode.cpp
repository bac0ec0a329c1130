// SPDX-License-Identifier: MIT
// --table: the docs/benchmarks-models.md tables. Every row runs in its own child process of this
// executable (the plain Google Benchmark mode, one benchmark selected), because the peak RSS
// (VmHWM) is per process: a row's figure then holds its own model, input and runs alone. The
// parent reads the child's JSON report and prints a markdown row or one JSON line.
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "bench_common.hpp"
#include "modes.hpp"

namespace gmf::bench {

namespace fs = std::filesystem;

namespace {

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

}  // namespace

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
        std::printf("\ntraining step (forward + loss + backward + optimiser step), %s threads\n\n",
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
                            r.median_ms, r.min_ms, r.cpu_ms, r.runs, r.peak_rss_mib, r.load_before,
                            notes_of(r).c_str());
            }
            std::fflush(stdout);
        }
    }
    return 0;
}

}  // namespace gmf::bench
