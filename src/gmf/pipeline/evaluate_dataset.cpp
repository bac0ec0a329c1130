// SPDX-License-Identifier: MIT
#include "gmf/pipeline/evaluate_dataset.hpp"

#include <chrono>
#include <map>
#include <memory>

#include "gmf/core/progress.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/io/point_cloud_io.hpp"

namespace gmf::pipeline {

namespace {

std::uint64_t pair_seed(std::uint64_t seed, const data::FragmentPair& p) {
    // FNV-1a over the pair's identity: stable across runs, platforms and pair orders.
    std::uint64_t h = 1469598103934665603ULL ^ seed;
    auto mix = [&h](std::uint64_t v) {
        for (int b = 0; b < 8; ++b) {
            h ^= (v >> (8 * b)) & 0xff;
            h *= 1099511628211ULL;
        }
    };
    for (char ch : p.scene) mix(static_cast<unsigned char>(ch));
    mix(static_cast<std::uint64_t>(p.i));
    mix(static_cast<std::uint64_t>(p.j));
    return h;
}

}  // namespace

EvaluateResult evaluate_dataset(const data::FragmentDataset& dataset,
                                const EvaluateOptions& options) {
    options.registration.validate();
    options.protocol.validate();
    const auto t_start = std::chrono::steady_clock::now();
    EvaluateResult out;
    std::map<std::filesystem::path, std::shared_ptr<const geometry::Keypoints>> cache;
    auto keypoints = [&](const std::filesystem::path& path) {
        auto it = cache.find(path);
        if (it != cache.end()) return it->second;
        auto kp = std::make_shared<const geometry::Keypoints>(
            geometry::fpfh_keypoints(io::read_point_cloud(path), options.registration.fpfh));
        cache.emplace(path, kp);
        return kp;
    };

    const auto& pairs = dataset.pairs();
    Progress progress("evaluate " + options.registration.method, pairs.size(), options.progress);
    std::size_t successes = 0;
    for (const auto& p : pairs) {
        evaluation::PairResult r;
        r.scene = p.scene;
        r.i = p.i;
        r.j = p.j;
        r.T_gt = p.T_gt;
        r.repeated = p.repeated;
        r.overlap = p.overlap;

        RegisterOptions ro = options.registration;
        ro.seed = pair_seed(ro.seed, p);
        const auto src = keypoints(p.src_cloud);
        const auto tgt = keypoints(p.tgt_cloud);
        const Correspondences c = match_keypoints(*src, *tgt, ro);
        const auto labels =
            correspondence::inlier_labels(c, p.T_gt, options.protocol.inlier_threshold_m);
        r.num_correspondences = c.size();
        r.input_inlier_ratio = correspondence::inlier_ratio(labels);

        const auto t0 = std::chrono::steady_clock::now();
        const auto est = estimate_transform(c, ro);
        r.time_ms =
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                .count();
        r.valid = est.valid;
        r.reason = est.reason;
        r.T_tgt_src = est.T_tgt_src;
        if (est.inlier_mask.size() == labels.size()) {
            r.inliers = evaluation::inlier_scores(est.inlier_mask, labels);
        } else {
            r.inliers = evaluation::inlier_scores(std::vector<std::uint8_t>(labels.size(), 0),
                                                  labels);
        }
        evaluation::score_pair(r, options.protocol);
        successes += r.success;
        out.pairs.push_back(std::move(r));
        progress.tick(1, "RR " + std::to_string(100 * successes / out.pairs.size()) + "%");
    }
    progress.finish();
    out.summary = evaluation::summarize(out.pairs);
    out.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    return out;
}

}  // namespace gmf::pipeline
