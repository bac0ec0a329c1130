// SPDX-License-Identifier: MIT
#include "gmf/pipeline/evaluate_dataset.hpp"

#include <chrono>
#include <cstdio>
#include <map>
#include <memory>

#include "gmf/core/error.hpp"
#include "gmf/core/memory.hpp"
#include "gmf/core/progress.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/io/rgbd.hpp"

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

// The reference views of the fragments, decoded (or rendered) once per fragment and shared by its
// pairs. A missing view is an error naming the pair and the file the dataset layout expects (a GMF
// model must not be scored on pairs it cannot see), unless texture-missing mode renders one.
class ViewCache {
   public:
    explicit ViewCache(const EvaluateOptions& options) : options_(options) {}

    PairViews views(const data::FragmentPair& p) {
        if (p.scene != scene_) {  // pairs come scene by scene: keep one scene's views at a time
            cache_.clear();
            scene_ = p.scene;
        }
        PairViews v;
        load(p, p.src_image, p.src_cloud, p.j, &v.src_image, &v.src_name, &v.src_camera);
        load(p, p.tgt_image, p.tgt_cloud, p.i, &v.tgt_image, &v.tgt_name, &v.tgt_camera);
        return v;
    }
    std::size_t rendered() const { return rendered_; }

   private:
    struct Entry {
        ColorImage image;
        std::string name;
        std::optional<ViewCamera> camera;  // the fragment layout's intrinsics, or the render's
    };
    void load(const data::FragmentPair& p, const std::filesystem::path& image,
              const std::filesystem::path& cloud, int k, ColorImage* out, std::string* name,
              std::optional<ViewCamera>* camera) {
        const std::filesystem::path key = image.empty() ? cloud : image;
        auto it = cache_.find(key);
        if (it == cache_.end()) {
            Entry e;
            if (!image.empty()) {
                e.image = io::read_color_image(image);
                e.name = image.string();
                // Fragments are in their image's camera frame, so K alone projects them.
                const auto intrinsics = cloud.parent_path() / "camera-intrinsics.txt";
                if (std::filesystem::exists(intrinsics)) {
                    e.camera = ViewCamera{io::read_intrinsics(intrinsics, e.image.width,
                                                              e.image.height)};
                }
            } else if (options_.render_missing_views) {
                const PointCloud c = io::read_point_cloud(cloud);
                const auto T = geometry::default_virtual_camera(c, options_.render.intrinsics);
                e.image = geometry::render_points(c, T, options_.render).image;
                e.camera = ViewCamera{options_.render.intrinsics, T};
                e.name = "rendered from " + cloud.string();
                ++rendered_;
            } else {
                std::filesystem::path expected = cloud;
                expected.replace_extension(".color.png");
                throw IoError(p.scene + " pair (" + std::to_string(p.i) + ", " +
                              std::to_string(p.j) + "): method '" + options_.registration.method +
                              "' needs fragment " + std::to_string(k) + "'s image, and " +
                              expected.string() +
                              " does not exist (texture-missing mode renders one: "
                              "--texture-missing render)");
            }
            it = cache_.emplace(key, std::move(e)).first;
        }
        *out = it->second.image;
        *name = it->second.name;
        *camera = it->second.camera;
    }

    const EvaluateOptions& options_;
    std::map<std::filesystem::path, Entry> cache_;
    std::string scene_;
    std::size_t rendered_ = 0;
};

}  // namespace

namespace {

void record_error(evaluation::PairResult& r, const Error& e, std::size_t* errors) {
    r.valid = false;
    r.error = true;
    r.reason = std::string("error: ") + e.what();
    r.T_tgt_src = Eigen::Matrix4d::Identity();
    ++*errors;
    std::fprintf(stderr, "evaluate: pair %s %d-%d: %s\n", r.scene.c_str(), r.j, r.i, e.what());
}

}  // namespace

EvaluateResult evaluate_dataset(const data::FragmentDataset& dataset,
                                const EvaluateOptions& options) {
    options.registration.validate();
    if (options.render_missing_views) options.render.validate();
    options.view_perturbation.validate();
    if (options.perturbed_view != 0 && options.perturbed_view != 1) {
        throw InvalidArgument("EvaluateOptions.perturbed_view = " +
                              std::to_string(options.perturbed_view) +
                              ": must be 0 (source) or 1 (target)");
    }
    options.protocol.validate();
    const auto t_start = std::chrono::steady_clock::now();
    EvaluateResult out;
    const std::shared_ptr<KeypointCache> cache =
        options.keypoints ? options.keypoints : std::make_shared<KeypointCache>();
    auto keypoints = [&](const std::filesystem::path& path) {
        return cache->get(path, options.registration.fpfh);
    };

    ViewCache view_cache(options);
    // Free-space verification's view of each fragment, read once per scene like the descriptors.
    std::map<std::filesystem::path, FreeSpaceView> free_space_views;
    const auto free_space_view = [&](const std::filesystem::path& cloud,
                                     const std::optional<ViewCamera>& camera) -> const FreeSpaceView& {
        auto it = free_space_views.find(cloud);
        if (it == free_space_views.end()) {
            it = free_space_views
                     .emplace(cloud, make_free_space_view(io::read_point_cloud(cloud),
                                                          options.registration.free_space, camera))
                     .first;
        }
        return it->second;
    };
    const auto& pairs = dataset.pairs();
    Progress progress("evaluate " + options.registration.method, pairs.size(), options.progress);
    std::size_t successes = 0;
    std::string scene;
    for (const auto& p : pairs) {
        // Pairs come scene by scene: a cache of this call keeps one scene's descriptors, so memory
        // stays flat over a long dataset (scripts/soak). A shared cache (options.keypoints) is
        // kept whole for the caller's next call.
        if (p.scene != scene) {
            if (!options.keypoints) cache->clear();
            free_space_views.clear();
            scene = p.scene;
        }
        evaluation::PairResult r = evaluation::pair_result_for(p);

        try {
            RegisterOptions ro = options.registration;
            ro.seed = pair_seed(ro.seed, p);
            const auto src = keypoints(p.src_cloud);
            const auto tgt = keypoints(p.tgt_cloud);
            const Correspondences c = match_keypoints(*src, *tgt, ro);
            const auto labels =
                correspondence::inlier_labels(c, p.T_gt, options.protocol.inlier_threshold_m);
            r.num_correspondences = c.size();
            r.input_inlier_ratio = correspondence::inlier_ratio(labels);

            PairViews views = ro.estimator.needs_images ? view_cache.views(p) : PairViews();
            if (ro.estimator.needs_images && options.view_perturbation.kind != data::PerturbationKind::none) {
                Rng rng = Rng(ro.seed).fork(0x7065727475ULL);  // its own stream, the pair's seed
                data::perturb_one_view(&views, options.view_perturbation, options.perturbed_view, rng);
            }
            // Reading and rendering the clouds is not the method's time, as descriptors are not.
            const FreeSpaceView* src_view =
                ro.free_space.enabled ? &free_space_view(p.src_cloud, views.src_camera) : nullptr;
            const FreeSpaceView* tgt_view =
                ro.free_space.enabled ? &free_space_view(p.tgt_cloud, views.tgt_camera) : nullptr;
            const auto t0 = std::chrono::steady_clock::now();
            std::optional<std::vector<estimators::SC2PCRHypothesis>> hypotheses;
            auto est = estimate_transform(c, ro, views, &hypotheses);
            if (ro.free_space.enabled) {
                out.free_space_changes +=
                    verify_free_space(*src_view, *tgt_view, c, ro.free_space, ro.sc2pcr_search(),
                                      ro.ransac.inlier_threshold, ro.ransac.refine_iterations, &est,
                                      hypotheses ? &*hypotheses : nullptr)
                        .changed;
            }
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
            r.weight_auc = evaluation::ranking_auc(est.inlier_probability, labels);
            if (out.details.size() < options.detailed_pairs) {
                out.details.push_back(PairDetail{p, c, labels, est});
            }
        } catch (const Error& e) {
            if (!options.keep_going) throw;
            record_error(r, e, &out.errors);
        }
        evaluation::score_pair(r, options.protocol);
        successes += r.success;
        out.pairs.push_back(std::move(r));
        out.rss_mib.push_back(resident_mib());
        progress.tick(1, "RR " + std::to_string(100 * successes / out.pairs.size()) + "%");
    }
    progress.finish();
    out.summary = evaluation::summarize(out.pairs);
    out.rendered_views = view_cache.rendered();
    out.seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    return out;
}

}  // namespace gmf::pipeline
