// SPDX-License-Identifier: MIT
#include "gmf/pipeline/register_pair.hpp"

#include <algorithm>
#include <chrono>

#include "gmf/core/error.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/correspondence/sampling.hpp"
#include "gmf/estimators/svd.hpp"
#include "gmf/evaluation/protocol.hpp"

namespace gmf::pipeline {

namespace {
double ms_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

RegisterOptions RegisterOptions::for_dataset(const std::string& name) {
    const evaluation::Protocol protocol = evaluation::Protocol::for_dataset(name);  // checks name
    RegisterOptions o;
    if (protocol.name == "KITTI") {
        o.fpfh = geometry::FPFHOptions::for_voxel(0.3);
        o.ransac.inlier_threshold = protocol.inlier_threshold_m;
        o.sc2pcr.refine_threshold = 2 * protocol.inlier_threshold_m;
    }
    return o;
}

void RegisterOptions::validate() const {
    const auto& names = method_names();
    if (!estimator && std::find(names.begin(), names.end(), method) == names.end()) {
        std::string list;
        for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
        throw InvalidArgument("RegisterOptions.method = '" + method + "': must be one of " + list);
    }
    fpfh.validate();
    ransac.validate();
    sc2pcr.validate();
    free_space.validate();
}

estimators::SC2PCROptions RegisterOptions::sc2pcr_search() const {
    estimators::SC2PCROptions so = sc2pcr;
    so.inlier_threshold = ransac.inlier_threshold;
    return so;
}

const std::vector<std::string>& method_names() {
    static const std::vector<std::string> names = {"ransac", "sc2pcr", "fgr", "svd"};
    return names;
}

estimators::RegistrationResult estimate_transform(
    const Correspondences& c, const RegisterOptions& options, const PairViews& views,
    std::optional<std::vector<estimators::SC2PCRHypothesis>>* sc2pcr_hypotheses) {
    options.validate();
    if (options.estimator) {
        if (options.estimator.needs_images && !views.has_images()) {
            const bool src = views.src_image.empty();
            throw InvalidArgument("method '" + options.method + "' fuses the pair's images, but " +
                                  (src ? "the source" : "the target") + " has none" +
                                  " (give both views, e.g. --src-image/--tgt-image)");
        }
        return options.estimator(c, views);
    }
    if (options.method == "ransac") {
        estimators::RANSACOptions ro = options.ransac;
        ro.seed = options.seed;
        return estimators::ransac(c, ro);
    }
    if (options.method == "sc2pcr") {
        std::vector<estimators::SC2PCRHypothesis>* out = nullptr;
        if (sc2pcr_hypotheses) out = &sc2pcr_hypotheses->emplace();
        return estimators::sc2pcr(c, options.sc2pcr_search(), nullptr, out);
    }
    if (options.method == "fgr") return estimators::fgr(c, options.fgr);
    return estimators::svd_all(c, options.ransac.inlier_threshold);
}

Correspondences match_keypoints(const geometry::Keypoints& src, const geometry::Keypoints& tgt,
                                const RegisterOptions& options) {
    Correspondences c = correspondence::match_descriptors(src, tgt, options.match);
    if (options.max_correspondences && c.size() > options.max_correspondences) {
        // A stream of its own, so sampling does not shift RANSAC's draws.
        Rng rng = Rng(options.seed).fork(0x5a3b1e);
        c = correspondence::sample_correspondences(c, options.max_correspondences, rng);
    }
    return c;
}

namespace {

// The last steps of both entry points: out->result and out->estimation_ms from
// out->correspondences.
void register_estimate_and_refine(const PointCloud& src, const PointCloud& tgt,
                                  const RegisterOptions& options, const PairViews& views,
                                  PairRegistration* out_ptr) {
    PairRegistration& out = *out_ptr;
    const auto t0 = std::chrono::steady_clock::now();
    std::optional<std::vector<estimators::SC2PCRHypothesis>> hypotheses;
    out.result = estimate_transform(out.correspondences, options, views, &hypotheses);
    if (options.free_space.enabled) {
        out.free_space = verify_free_space(
            make_free_space_view(src, options.free_space, views.src_camera),
            make_free_space_view(tgt, options.free_space, views.tgt_camera), out.correspondences,
            options.free_space, options.sc2pcr_search(), options.ransac.inlier_threshold,
            options.ransac.refine_iterations, &out.result, hypotheses ? &*hypotheses : nullptr);
    }
    if (options.icp && out.result.valid) {
        const auto refined =
            estimators::icp_refine(src, tgt, out.result.T_tgt_src, options.icp_options);
        if (refined.valid) {
            // The mask must describe the transform we return, not the pre-ICP one.
            out.result.T_tgt_src = refined.T_tgt_src;
            out.result.inlier_mask = correspondence::inlier_labels(
                out.correspondences, refined.T_tgt_src, options.ransac.inlier_threshold);
            out.result.num_inliers = std::size_t(
                std::count(out.result.inlier_mask.begin(), out.result.inlier_mask.end(), 1));
        }
    }
    out.estimation_ms = ms_since(t0);
}

}  // namespace

PairRegistration register_clouds(const PointCloud& src, const PointCloud& tgt,
                                 const RegisterOptions& options, const PairViews& views) {
    options.validate();
    PairRegistration out;
    auto t0 = std::chrono::steady_clock::now();
    const auto src_kp = geometry::fpfh_keypoints(src, options.fpfh);
    const auto tgt_kp = geometry::fpfh_keypoints(tgt, options.fpfh);
    out.descriptor_ms = ms_since(t0);

    t0 = std::chrono::steady_clock::now();
    out.correspondences = match_keypoints(src_kp, tgt_kp, options);
    out.matching_ms = ms_since(t0);
    register_estimate_and_refine(src, tgt, options, views, &out);
    return out;
}

PairRegistration register_correspondences(Correspondences correspondences, const PointCloud& src,
                                          const PointCloud& tgt, const RegisterOptions& options,
                                          const PairViews& views) {
    options.validate();
    PairRegistration out;
    out.correspondences = std::move(correspondences);
    register_estimate_and_refine(src, tgt, options, views, &out);
    return out;
}

}  // namespace gmf::pipeline
