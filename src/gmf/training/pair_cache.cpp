// SPDX-License-Identifier: MIT
#include "gmf/training/pair_cache.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <map>
#include <optional>
#include <memory>
#include <nlohmann/json.hpp>

#include "gmf/core/error.hpp"
#include "gmf/core/progress.hpp"
#include "gmf/data/datasets/descriptor_cache.hpp"
#include "gmf/geometry/fpfh_json.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/point_cloud_io.hpp"
#include "gmf/models/state_dict.hpp"

namespace gmf::training {

namespace fs = std::filesystem;

namespace {

std::string pair_cache_hash(const std::string& text) {
    std::uint64_t h = 1469598103934665603ULL;  // FNV-1a: stable across runs and platforms
    for (unsigned char ch : text) {
        h ^= ch;
        h *= 1099511628211ULL;
    }
    char buf[17];
    std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
    return buf;
}

nlohmann::json pair_cache_options_json(const PrepareOptions& o) {
    // One flat object (the cache key hashes its dump; objects keep their keys sorted).
    nlohmann::json j = geometry::fpfh_options_json(o.fpfh);
    j["mutual"] = o.match.mutual;
    j["descriptors"] = o.descriptor_dir.empty()
                           ? std::string("fpfh")
                           : o.descriptor_kind + ":" + fs::absolute(o.descriptor_dir).string();
    return j;
}

// What a cache file must have been made from: the two clouds as they are now.
std::string pair_cache_fingerprint(const data::FragmentPair& p) {
    nlohmann::json j;
    for (const auto& [key, path] : {std::pair{"src", p.src_cloud}, std::pair{"tgt", p.tgt_cloud}}) {
        std::error_code ec;
        const auto size = fs::file_size(path, ec);
        const auto mtime = fs::last_write_time(path, ec);
        j[key] = {{"file", path.filename().string()},
                  {"size", ec ? 0 : size},
                  {"mtime", ec ? 0 : static_cast<long long>(mtime.time_since_epoch().count())}};
    }
    return j.dump();
}

torch::Tensor pair_cache_string_tensor(const std::string& s) {
    torch::Tensor t = torch::empty({static_cast<int64_t>(s.size())}, torch::kUInt8);
    std::copy(s.begin(), s.end(), reinterpret_cast<char*>(t.data_ptr<std::uint8_t>()));
    return t;
}

std::string pair_cache_tensor_string(const torch::Tensor& t) {
    const torch::Tensor c = t.to(torch::kUInt8).contiguous();
    const auto* p = reinterpret_cast<const char*>(c.data_ptr<std::uint8_t>());
    return std::string(p, p + c.numel());
}

torch::Tensor pair_cache_points(const std::vector<Eigen::Vector3d>& v) {
    torch::Tensor t = torch::empty({static_cast<int64_t>(v.size()), 3}, torch::kFloat64);
    auto a = t.accessor<double, 2>();
    for (size_t i = 0; i < v.size(); ++i) {
        for (int d = 0; d < 3; ++d) a[static_cast<int64_t>(i)][d] = v[i][d];
    }
    return t;
}

void pair_cache_write(const fs::path& path, const Correspondences& c, const std::string& fp) {
    const auto n = static_cast<int64_t>(c.size());
    torch::Tensor si = torch::empty({n}, torch::kInt64), ti = torch::empty({n}, torch::kInt64);
    if (c.src_index.size() == c.size()) {
        std::copy(c.src_index.begin(), c.src_index.end(), si.data_ptr<int64_t>());
        std::copy(c.tgt_index.begin(), c.tgt_index.end(), ti.data_ptr<int64_t>());
    } else {
        si.fill_(-1);
        ti.fill_(-1);
    }
    fs::create_directories(path.parent_path());
    models::write_tensor_dict(path, {{"src", pair_cache_points(c.src)},
                                     {"tgt", pair_cache_points(c.tgt)},
                                     {"src_index", si},
                                     {"tgt_index", ti},
                                     {"fingerprint", pair_cache_string_tensor(fp)}});
}

// The cached correspondences, or false when the file is absent or was made from other clouds.
bool pair_cache_read(const fs::path& path, const std::string& fp, Correspondences* c) {
    if (!fs::exists(path)) return false;
    std::map<std::string, torch::Tensor> d;
    for (auto& [k, v] : models::read_tensor_dict(path)) d[k] = v;
    for (const char* key : {"src", "tgt", "src_index", "tgt_index", "fingerprint"}) {
        if (!d.count(key)) throw FormatError(path.string() + ": cache file without '" + key + "'");
    }
    if (pair_cache_tensor_string(d["fingerprint"]) != fp) return false;
    const torch::Tensor src = d["src"].to(torch::kFloat64).contiguous();
    const torch::Tensor tgt = d["tgt"].to(torch::kFloat64).contiguous();
    if (src.dim() != 2 || src.size(1) != 3 || tgt.sizes() != src.sizes() ||
        d["src_index"].numel() != src.size(0) || d["tgt_index"].numel() != src.size(0)) {
        throw FormatError(path.string() + ": cache file with inconsistent shapes");
    }
    const int64_t n = src.size(0);
    auto s = src.accessor<double, 2>();
    auto t = tgt.accessor<double, 2>();
    *c = Correspondences();
    c->reserve(static_cast<size_t>(n));
    for (int64_t i = 0; i < n; ++i) {
        c->src.emplace_back(s[i][0], s[i][1], s[i][2]);
        c->tgt.emplace_back(t[i][0], t[i][1], t[i][2]);
    }
    const torch::Tensor si = d["src_index"].to(torch::kInt64).contiguous();
    const torch::Tensor ti = d["tgt_index"].to(torch::kInt64).contiguous();
    if (n > 0 && si[0].item<int64_t>() >= 0) {
        c->src_index.assign(si.data_ptr<int64_t>(), si.data_ptr<int64_t>() + n);
        c->tgt_index.assign(ti.data_ptr<int64_t>(), ti.data_ptr<int64_t>() + n);
    }
    validate_correspondences(*c, path.string().c_str());
    return true;
}

}  // namespace

void PrepareOptions::validate() const {
    fpfh.validate();
    if (min_correspondences < 3) {
        throw InvalidArgument("PrepareOptions.min_correspondences = " +
                              std::to_string(min_correspondences) + ": must be >= 3");
    }
}

bool is_3dmatch_test_scene(const std::string& scene) {
    static const std::array<const char*, 8> kScenes = {
        "7-scenes-redkitchen",
        "sun3d-home_at-home_at_scan1_2013_jan_1",
        "sun3d-home_md-home_md_scan9_2012_sep_30",
        "sun3d-hotel_uc-scan3",
        "sun3d-hotel_umd-maryland_hotel1",
        "sun3d-hotel_umd-maryland_hotel3",
        "sun3d-mit_76_studyroom-76-1studyroom2",
        "sun3d-mit_lab_hj-lab_hj_tea_nov_2_2012_scan1_erika"};
    return std::find(kScenes.begin(), kScenes.end(), scene) != kScenes.end();
}

PreparedPairs prepare_pairs(const data::FragmentDataset& dataset, const PrepareOptions& options) {
    options.validate();
    PreparedPairs out;
    if (!options.cache_dir.empty()) {
        std::error_code ec;
        fs::path root = fs::weakly_canonical(dataset.root(), ec);
        if (ec) root = fs::absolute(dataset.root());
        const nlohmann::json key = {{"dataset", root.string()},
                                    {"options", pair_cache_options_json(options)}};
        out.cache_folder = options.cache_dir / pair_cache_hash(key.dump());
        fs::create_directories(out.cache_folder);
        io::remove_stale_temporaries(out.cache_folder, /*recursive=*/true);
        io::write_file_atomic(out.cache_folder / "cache.json", key.dump(2) + "\n");
    }
    // Descriptors per fragment, kept while its scene is being processed.
    std::map<fs::path, std::shared_ptr<const geometry::Keypoints>> keypoints;
    std::string current_scene;
    std::optional<data::DescriptorCache> descriptors;
    if (!options.descriptor_dir.empty()) {
        descriptors.emplace(options.descriptor_dir,
                            data::parse_descriptor_kind(options.descriptor_kind));
    }
    const auto fragment = [&](const std::string& scene, int k, const fs::path& path) {
        auto it = keypoints.find(path);
        if (it != keypoints.end()) return it->second;
        std::shared_ptr<const geometry::Keypoints> kp;
        if (descriptors) {
            data::DescriptorFrame f = descriptors->load(scene, k);
            kp = std::make_shared<const geometry::Keypoints>(
                geometry::Keypoints{std::move(f.keypoints), std::move(f.features)});
        } else {
            kp = std::make_shared<const geometry::Keypoints>(
                geometry::fpfh_keypoints(io::read_point_cloud(path), options.fpfh));
        }
        keypoints.emplace(path, kp);
        return kp;
    };

    Progress progress("prepare " + dataset.root().filename().string(), dataset.pairs().size(),
                      options.progress);
    for (const data::FragmentPair& p : dataset.pairs()) {
        if (p.scene != current_scene) {
            keypoints.clear();
            current_scene = p.scene;
        }
        PairSample s = pair_sample_without_correspondences(p);
        const std::string fp = pair_cache_fingerprint(p);
        const fs::path file = out.cache_folder.empty()
                                  ? fs::path()
                                  : out.cache_folder / p.scene /
                                        (std::to_string(p.i) + "_" + std::to_string(p.j) + ".pt");
        if (!file.empty() && pair_cache_read(file, fp, &s.correspondences)) {
            ++out.loaded;
        } else {
            s.correspondences = correspondence::match_descriptors(
                *fragment(p.scene, p.j, p.src_cloud), *fragment(p.scene, p.i, p.tgt_cloud),
                options.match);
            if (!file.empty()) pair_cache_write(file, s.correspondences, fp);
            ++out.computed;
        }
        progress.tick(1, std::to_string(out.loaded) + " cached");
        if (s.correspondences.size() < options.min_correspondences) {
            ++out.skipped;
            continue;
        }
        out.pairs.push_back(std::move(s));
    }
    progress.finish();
    return out;
}

PairSample pair_sample_without_correspondences(const data::FragmentPair& p) {
    PairSample s;
    s.scene = p.scene;
    s.i = p.i;
    s.j = p.j;
    s.T_gt = p.T_gt;
    s.overlap = p.overlap;
    s.repeated = p.repeated;
    s.src_image = p.src_image;
    s.tgt_image = p.tgt_image;
    return s;
}

void require_views(const PairSample& pair, const std::string& why) {
    if (!pair.src_image.empty() && !pair.tgt_image.empty()) return;
    throw IoError(pair.scene + " pair (" + std::to_string(pair.i) + ", " + std::to_string(pair.j) +
                  "): no reference image for fragment " +
                  std::to_string(pair.src_image.empty() ? pair.j : pair.i) + " (" + why + ")");
}

}  // namespace gmf::training
