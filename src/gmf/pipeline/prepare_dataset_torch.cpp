// SPDX-License-Identifier: MIT
#include "gmf/pipeline/prepare_dataset.hpp"

#include <algorithm>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "gmf/core/error.hpp"
#include "gmf/correspondence/labels.hpp"
#include "gmf/data/datasets/fragment_dataset.hpp"
#include "gmf/data/datasets/kitti_layout.hpp"
#include "gmf/data/datasets/kitti_odometry.hpp"
#include "gmf/data/datasets/rgbd_fragments.hpp"
#include "gmf/evaluation/protocol.hpp"
#include "gmf/geometry/fpfh_json.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/pipeline/register_pair.hpp"
#include "gmf/training/pair_cache.hpp"

namespace gmf::pipeline {

namespace {

namespace fs = std::filesystem;

// One (layout root, benchmark) to prepare, and what to call it in the summary.
struct PrepareTarget {
    std::string label;
    fs::path root;
    std::string benchmark;
    std::vector<std::string> scenes;  // empty: all of the benchmark's
};

bool prepare_has_sequences(const fs::path& dir) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
        if (e.is_directory() && e.path().filename().string().rfind("seq-", 0) == 0) return true;
    }
    return false;
}

std::vector<PrepareTarget> prepare_fragment_targets(const std::string& label, const fs::path& root,
                                                    const std::string& benchmark) {
    std::vector<PrepareTarget> t;
    const std::vector<std::string> benches =
        benchmark == "all" ? data::FragmentDataset::benchmarks(root) : std::vector{benchmark};
    if (benches.empty()) throw IoError(root.string() + ": no benchmarks/<name>/ folder");
    for (const auto& b : benches) t.push_back({label, root, b, {}});
    return t;
}

}  // namespace

DatasetPreparationResult prepare_dataset(const DatasetPreparationOptions& a) {
    const fs::path& root = a.root;
    const fs::path& out = a.out;
    if (!fs::is_directory(root)) throw IoError(root.string() + ": no such dataset folder");
    fs::create_directories(out);
    io::remove_stale_temporaries(out, /*recursive=*/true);
    const bool kitti = a.dataset == "kitti";
    const Shard shard = a.shard;
    shard.validate();
    if (kitti && !shard.whole()) {
        throw InvalidArgument("--shard " + shard.str() + " with kitti: the ground truth's ICP is cached "
                              "per sequence; give each machine its own --sequences instead");
    }

    std::vector<PrepareTarget> targets;
    nlohmann::json layout;  // what was built, for prepared.json
    if (a.dataset == "synth") {
        std::vector<std::string> splits = a.splits;
        if (splits.empty()) {
            for (const char* s : {"train", "val", "test"}) {
                if (fs::is_directory(root / s)) splits.push_back(s);
            }
        }
        if (splits.empty()) throw IoError(root.string() + ": no train/val/test split (not a `gmf synth` root)");
        for (const auto& s : splits) {
            for (auto& t : prepare_fragment_targets(s, data::resolve_split(root, s), a.benchmark)) {
                targets.push_back(t);
            }
        }
    } else if (a.dataset == "3dmatch" || a.dataset == "3dlomatch") {
        const std::string b = a.dataset == "3dmatch" ? "3DMatch" : "3DLoMatch";
        targets = prepare_fragment_targets("test", root, b);
    } else if (a.dataset == "3dmatch-rgbd") {
        // ROOT is one scene (it has seq-* folders) or a folder of scenes.
        std::vector<fs::path> scenes;
        if (prepare_has_sequences(root)) {
            scenes.push_back(root);
        } else {
            for (const auto& e : fs::directory_iterator(root)) {
                if (e.is_directory() && prepare_has_sequences(e.path())) scenes.push_back(e.path());
            }
            std::sort(scenes.begin(), scenes.end());
        }
        if (scenes.empty()) throw IoError(root.string() + ": no scene with seq-* folders");
        data::RgbdFragmentOptions ro;
        ro.image_rule = data::parse_fragment_image_rule(a.image_rule);
        ro.progress = a.progress;
        ro.shard = shard;
        nlohmann::json built = nlohmann::json::array();
        std::vector<std::string> complete;
        for (const auto& scene : scenes) {
            if (training::is_3dmatch_test_scene(scene.filename().string())) {
                std::fprintf(stderr,
                             "gmf prepare: %s is a 3DMatch test scene: use it for evaluation only\n",
                             scene.filename().string().c_str());
            }
            const auto r = data::build_fragments(scene, out / "layout", ro);
            built.push_back({{"scene", r.scene},
                             {"fragments", r.fragments.size()},
                             {"built", r.built},
                             {"kept", r.kept},
                             {"missing", r.missing},
                             {"3DMatch_pairs", r.match_pairs},
                             {"3DLoMatch_pairs", r.lomatch_pairs}});
            if (r.complete) {
                complete.push_back(r.scene);
            } else {
                std::fprintf(stderr,
                             "gmf prepare: %s: %zu fragments of other shards are not fused yet; "
                             "its pairs are prepared by a pass once they are\n",
                             r.scene.c_str(), r.missing);
            }
        }
        layout["scenes"] = built;
        layout["image_rule"] = a.image_rule;
        if (!complete.empty()) {
            targets = prepare_fragment_targets("rgbd", out / "layout", a.benchmark);
            for (auto& t : targets) t.scenes = complete;
        }
    } else if (kitti) {
        data::KittiOdometryOptions ko;
        ko.split = a.kitti_split;
        ko.sequences = a.sequences;
        ko.cache_dir = out / "icp";
        ko.progress = a.progress;
        const data::KittiOdometryDataset ds(root, ko);
        data::KittiLayoutOptions lo;
        lo.progress = a.progress;
        const auto r = data::write_kitti_layout(ds, out / "layout", lo);
        layout = {{"split", a.kitti_split}, {"pairs", r.pairs}, {"scans_written", r.scans_written},
                  {"scans_kept", r.scans_kept}, {"images", r.images}};
        targets = prepare_fragment_targets(a.kitti_split, out / "layout", "KITTI");
    } else {
        throw InvalidArgument("gmf prepare: unknown dataset '" + a.dataset +
                              "' (synth, 3dmatch, 3dlomatch, 3dmatch-rgbd, kitti)");
    }

    training::PrepareOptions po;
    // The dataset's FPFH (spec §6: 0.05 m, KITTI 0.3 m), or PointDSC's radii for --voxel;
    // prepared.json records it so evaluate/experiment on the cache match the same way.
    po.fpfh = a.voxel > 0 ? geometry::FPFHOptions::for_voxel(a.voxel)
                          : pipeline::RegisterOptions::for_dataset(kitti ? "KITTI" : "3DMatch").fpfh;
    if (a.descriptors != "fpfh") {
        const std::string kind = a.descriptors == "fcgf" ? "fcgf" : "fpfh";
        if (a.descriptor_root.empty()) {
            throw InvalidArgument("--descriptors " + a.descriptors +
                                  ": give --descriptor-root (the folder of <scene>/cloud_bin_<k>_" +
                                  kind + ".npz)");
        }
        po.descriptor_dir = a.descriptor_root;
        po.descriptor_kind = kind;
    }
    po.cache_dir = out / "correspondences";
    po.progress = a.progress;
    const double tau = evaluation::Protocol::for_dataset(kitti ? "KITTI" : "3DMatch").inlier_threshold_m;

    DatasetPreparationResult result;
    nlohmann::json sets = nlohmann::json::array();
    for (const auto& t : targets) {
        data::FragmentDatasetOptions fo;
        fo.benchmark = t.benchmark;
        fo.scenes = t.scenes;
        fo.shard = shard;
        const data::FragmentDataset ds(t.root, fo);
        const training::PreparedPairs pp = training::prepare_pairs(ds, po);
        double ratio = 0, corr = 0;
        std::size_t with_images = 0;
        nlohmann::json pairs = nlohmann::json::array();
        for (const auto& p : pp.pairs) {
            const double r = correspondence::inlier_ratio(
                correspondence::inlier_labels(p.correspondences, p.T_gt, tau));
            ratio += r;
            corr += double(p.correspondences.size());
            const bool images = !p.src_image.empty() && !p.tgt_image.empty();
            with_images += images;
            pairs.push_back({{"scene", p.scene},
                             {"i", p.i},
                             {"j", p.j},
                             {"correspondences", p.correspondences.size()},
                             {"inlier_ratio", r},
                             {"overlap", p.overlap},
                             {"src_image", p.src_image.string()},
                             {"tgt_image", p.tgt_image.string()}});
        }
        const double n = pp.pairs.empty() ? 1.0 : double(pp.pairs.size());
        result.sets.push_back(
            {t.label, t.benchmark, pp.pairs.size(), pp.skipped, with_images, ratio / n, corr / n});
        sets.push_back({{"label", t.label},
                        {"root", fs::absolute(t.root).string()},
                        {"benchmark", t.benchmark},
                        {"cache_folder", fs::absolute(pp.cache_folder).string()},
                        {"pairs", pp.pairs.size()},
                        {"skipped", pp.skipped},
                        {"computed", pp.computed},
                        {"loaded", pp.loaded},
                        {"mean_inlier_ratio", ratio / n},
                        {"mean_correspondences", corr / n},
                        {"pairs_with_images", with_images},
                        {"per_pair", pairs}});
    }
    const nlohmann::json manifest = {{"format", "gmf-prepared"},
                                     {"dataset", a.dataset},
                                     {"source", fs::absolute(root).string()},
                                     {"descriptors", a.descriptors},
                                     {"inlier_threshold", tau},
                                     {"fpfh", geometry::fpfh_options_json(po.fpfh)},
                                     {"layout", layout},
                                     {"shard", {{"index", shard.index}, {"count", shard.count}}},
                                     {"sets", sets}};
    if (shard.whole()) {
        result.manifest = out / "prepared.json";
        io::write_file_atomic(result.manifest, manifest.dump(2) + "\n");
    } else {
        // prepared.json lists every pair: an unsharded rerun writes it from the shards' caches.
        const std::string name = "prepared.shard-" + std::to_string(shard.index) + "-of-" +
                                 std::to_string(shard.count) + ".json";
        result.manifest = out / name;
        io::write_file_atomic(result.manifest, manifest.dump(2) + "\n");
        if (a.progress) {
            std::fprintf(stderr,
                         "gmf prepare: shard %s written to %s; when every shard is done, the "
                         "same command without --shard writes prepared.json from their caches\n",
                         shard.str().c_str(), (out / name).string().c_str());
        }
    }
    return result;
}

std::string preparation_table(const DatasetPreparationResult& r) {
    std::string t = "| data | benchmark | pairs | skipped | mean inlier ratio (%) | mean "
                    "correspondences | pairs with images |\n|---|---|---:|---:|---:|---:|---:|\n";
    for (const auto& s : r.sets) {
        char line[512];
        std::snprintf(line, sizeof line, "| %s | %s | %zu | %zu | %.2f | %.0f | %zu |\n",
                      s.label.c_str(), s.benchmark.c_str(), s.pairs, s.skipped,
                      100.0 * s.mean_inlier_ratio, s.mean_correspondences, s.pairs_with_images);
        t += line;
    }
    return t;
}

}  // namespace gmf::pipeline
