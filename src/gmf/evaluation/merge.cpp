// SPDX-License-Identifier: MIT
#include "gmf/evaluation/merge.hpp"

#include <algorithm>
#include <map>

#include "gmf/core/error.hpp"

namespace gmf::evaluation {

namespace {

using nlohmann::json;

const json& field(const json& j, const char* key, const std::string& name) {
    if (!j.is_object() || !j.contains(key)) {
        throw FormatError(name + ": no \"" + key + "\" (not a `gmf evaluate --json` file?)");
    }
    return j.at(key);
}

template <typename T>
T get(const json& j, const char* key, const std::string& name) {
    try {
        return field(j, key, name).get<T>();
    } catch (const json::exception&) {
        throw FormatError(name + ": \"" + key + "\" has the wrong type");
    }
}

Eigen::Matrix4d matrix(const json& j, const char* key, const std::string& name) {
    const json& m = field(j, key, name);
    Eigen::Matrix4d T;
    if (!m.is_array() || m.size() != 4) throw FormatError(name + ": \"" + key + "\" is not 4x4");
    for (int r = 0; r < 4; ++r) {
        if (!m[r].is_array() || m[r].size() != 4 || !std::all_of(m[r].begin(), m[r].end(), [](const json& v) { return v.is_number(); })) {
            throw FormatError(name + ": \"" + key + "\" is not 4x4 numbers");
        }
        for (int c = 0; c < 4; ++c) T(r, c) = m[r][c].get<double>();
    }
    return T;
}

// The keys that must agree between the shards of one run.
constexpr const char* kRunKeys[] = {"method", "selection", "dataset", "options"};

}  // namespace

PairResult pair_from_json(const json& j, const Protocol& protocol, const std::string& name) {
    PairResult r;
    r.scene = get<std::string>(j, "scene", name);
    r.i = get<int>(j, "i", name);
    r.j = get<int>(j, "j", name);
    r.valid = get<bool>(j, "valid", name);
    if (j.contains("reason")) r.reason = get<std::string>(j, "reason", name);
    r.error = j.contains("error") && get<bool>(j, "error", name);
    r.repeated = get<bool>(j, "repeated", name);
    if (j.contains("overlap")) r.overlap = get<double>(j, "overlap", name);
    r.num_correspondences = get<std::size_t>(j, "num_correspondences", name);
    r.time_ms = get<double>(j, "time_ms", name);
    if (j.contains("weight_auc")) r.weight_auc = get<double>(j, "weight_auc", name);
    if (j.contains("hard_auc")) {
        r.hard_auc = get<double>(j, "hard_auc", name);
        r.outvoted = get<bool>(j, "outvoted", name);
    }
    r.T_tgt_src = matrix(j, "transform", name);
    r.T_gt = matrix(j, "T_gt", name);
    const auto input = get<std::size_t>(j, "input_inliers", name);
    if (input > r.num_correspondences) {
        throw FormatError(name + ": pair " + r.scene + " " + std::to_string(r.i) + "-" +
                          std::to_string(r.j) + " has more input inliers than correspondences");
    }
    // As correspondence::inlier_ratio computes it.
    r.input_inlier_ratio = r.num_correspondences ? double(input) / double(r.num_correspondences) : 0.0;
    try {
        r.inliers = inlier_scores_from_counts(get<std::size_t>(j, "predicted_inliers", name),
                                              get<std::size_t>(j, "true_inliers", name),
                                              get<std::size_t>(j, "true_positives", name));
    } catch (const InvalidArgument& e) {
        throw FormatError(name + ": " + e.what());
    }
    score_pair(r, protocol);
    return r;
}

MergedEvaluation merge_shards(const std::vector<json>& shards, const std::vector<std::string>& names) {
    if (shards.empty() || shards.size() != names.size()) {
        throw InvalidArgument("merge_shards: no shards given");
    }
    // Order by shard index and check that they are the N shards of one run.
    std::vector<std::size_t> order(shards.size());
    std::size_t count = 0;
    std::map<std::size_t, std::size_t> by_index;
    for (std::size_t k = 0; k < shards.size(); ++k) {
        const json& shard = field(shards[k], "shard", names[k]);
        const auto index = get<std::size_t>(shard, "index", names[k]);
        const auto n = get<std::size_t>(shard, "count", names[k]);
        if (k == 0) count = n;
        if (n != count) {
            throw InvalidArgument(names[k] + ": shard of " + std::to_string(n) + ", " + names[0] +
                                  ": of " + std::to_string(count));
        }
        if (index >= n) throw FormatError(names[k] + ": shard index " + std::to_string(index) + " of " + std::to_string(n));
        if (!by_index.emplace(index, k).second) {
            throw InvalidArgument(names[k] + " and " + names[by_index[index]] + ": both are shard " +
                                  std::to_string(index) + " of " + std::to_string(n));
        }
        for (const char* key : kRunKeys) {
            if (shards[k].value(key, json()) != shards[0].value(key, json())) {
                throw InvalidArgument(names[k] + ": \"" + key + "\" differs from " + names[0] +
                                      "'s: not shards of one run");
            }
        }
    }
    if (by_index.size() != count) {
        std::string missing;
        for (std::size_t i = 0; i < count; ++i)
            if (!by_index.count(i)) missing += (missing.empty() ? "" : ", ") + std::to_string(i);
        throw InvalidArgument("shards " + missing + " of " + std::to_string(count) +
                              " are missing");
    }
    std::size_t slot = 0;
    for (const auto& [index, k] : by_index) order[slot++] = k;

    // Benchmarks in the order the unsharded run has them (sorted, as FragmentDataset lists
    // them), each shard's records of a benchmark in shard order.
    std::vector<std::string> benchmarks;
    for (const std::size_t k : order) {
        for (const auto& [b, _] : field(shards[k], "benchmarks", names[k]).items()) {
            if (std::find(benchmarks.begin(), benchmarks.end(), b) == benchmarks.end()) benchmarks.push_back(b);
        }
    }
    std::sort(benchmarks.begin(), benchmarks.end());

    MergedEvaluation out;
    json& j = out.json;
    for (const char* key : kRunKeys) {
        if (shards[order[0]].contains(key)) j[key] = shards[order[0]][key];
    }
    json per_bench = json::object();
    json records = json::array();
    std::vector<PairResult> all;
    std::size_t errors = 0;
    for (const std::string& b : benchmarks) {
        std::vector<PairResult> pairs;
        json bj;
        double seconds = 0;
        std::size_t rendered = 0, bench_errors = 0;
        std::string label, protocol_name;
        json selection;
        for (const std::size_t k : order) {
            const json& benches = field(shards[k], "benchmarks", names[k]);
            if (!benches.contains(b)) continue;  // a shard with none of its pairs
            const json& sb = benches.at(b);
            const std::string shard_label = get<std::string>(sb, "label", names[k]);
            const std::string shard_protocol = get<std::string>(sb, "protocol", names[k]);
            if (!label.empty() && (shard_label != label || shard_protocol != protocol_name)) {
                throw InvalidArgument(names[k] + ": benchmark " + b + " is '" + shard_label +
                                      "' under " + shard_protocol + ", elsewhere '" + label +
                                      "' under " + protocol_name);
            }
            label = shard_label;
            protocol_name = shard_protocol;
            seconds += get<double>(sb, "seconds", names[k]);
            rendered += get<std::size_t>(sb, "rendered_views", names[k]);
            bench_errors += get<std::size_t>(sb, "errors", names[k]);
            if (sb.contains("selection")) {
                const json& s = sb.at("selection");
                if (selection.is_null()) {
                    selection = s;
                } else {
                    for (const char* c : {"learned", "ransac", "sc2pcr", "none"}) {
                        if (s.contains(c)) selection[c] = selection.value(c, 0LL) + s.at(c).get<long long>();
                    }
                }
            }
            const Protocol protocol = Protocol::for_dataset(shard_protocol);
            for (const json& record : field(shards[k], "per_pair", names[k])) {
                if (get<std::string>(record, "benchmark", names[k]) != b) continue;
                pairs.push_back(pair_from_json(record, protocol, names[k]));
                records.push_back(record);
            }
        }
        const Summary summary = summarize(pairs);
        bj = summary_json(summary);
        bj["seconds"] = seconds;
        bj["rendered_views"] = rendered;
        bj["errors"] = bench_errors;
        bj["label"] = label;
        bj["protocol"] = protocol_name;
        if (!selection.is_null()) bj["selection"] = selection;
        per_bench[b] = bj;
        errors += bench_errors;
        out.rows.push_back({label, summary});
        add_repeated_rows(label, pairs, &out.rows);
        all.insert(all.end(), pairs.begin(), pairs.end());
    }
    json top = summary_json(summarize(all));
    for (auto& [key, value] : top.items()) j[key] = value;
    j["benchmarks"] = per_bench;
    j["errors"] = errors;
    j["per_pair"] = records;
    j["merged_shards"] = count;
    return out;
}

}  // namespace gmf::evaluation
