// SPDX-License-Identifier: MIT
#include "gmf/data/datasets/fragment_dataset.hpp"

#include <algorithm>
#include <fstream>
#include <map>
#include <sstream>

#include "gmf/core/error.hpp"
#include "gmf/io/threedmatch.hpp"

namespace fs = std::filesystem;

namespace gmf::data {

namespace {

struct PairInfo {
    double overlap = -1.0;
    bool repeated = false;
};
using PairKey = std::pair<int, int>;

// pairs.csv: "i,j,overlap,repeated" with a header line.
std::map<PairKey, PairInfo> read_pairs_csv(const fs::path& path) {
    std::map<PairKey, PairInfo> out;
    std::ifstream in(path);
    if (!in) throw IoError(path.string() + ": cannot open");
    std::string line;
    int line_no = 0;
    while (std::getline(in, line)) {
        ++line_no;
        if (line.empty() || line[0] == '#' || (line_no == 1 && line.rfind("i,", 0) == 0)) continue;
        std::replace(line.begin(), line.end(), ',', ' ');
        std::istringstream ss(line);
        int i, j, rep;
        double ov;
        if (!(ss >> i >> j >> ov >> rep)) {
            throw FormatError(path.string() + ": line " + std::to_string(line_no) +
                              ": expected i,j,overlap,repeated");
        }
        out[{i, j}] = {ov, rep != 0};
    }
    return out;
}

}  // namespace

FragmentDataset::FragmentDataset(fs::path root, FragmentDatasetOptions options)
    : root_(std::move(root)), options_(std::move(options)) {
    const fs::path bench_dir = root_ / "benchmarks" / options_.benchmark;
    if (!fs::is_directory(root_ / "fragments")) {
        throw IoError(root_.string() + ": no fragments/ folder (expected the 3DMatch layout " +
                      "ROOT/fragments/<scene>/cloud_bin_<k>.ply)");
    }
    if (!fs::is_directory(bench_dir)) {
        std::string have;
        for (const auto& b : benchmarks(root_)) have += (have.empty() ? "" : ", ") + b;
        throw IoError(bench_dir.string() + ": no such benchmark folder (present: " +
                      (have.empty() ? "none" : have) + ")");
    }
    options_.shard.validate();
    read_pairs(bench_dir);
    if (!options_.shard.whole()) {
        const auto [begin, end] = options_.shard.block(pairs_.size());
        pairs_ = std::vector<FragmentPair>(pairs_.begin() + std::ptrdiff_t(begin),
                                           pairs_.begin() + std::ptrdiff_t(end));
    }
}

void FragmentDataset::read_pairs(const fs::path& bench_dir) {
    if (options_.scenes.empty()) {
        for (const auto& e : fs::directory_iterator(bench_dir)) {
            if (e.is_directory()) scenes_.push_back(e.path().filename().string());
        }
        std::sort(scenes_.begin(), scenes_.end());
    } else {
        scenes_ = options_.scenes;
    }
    for (const auto& scene : scenes_) {
        const fs::path sdir = bench_dir / scene;
        const fs::path log = sdir / "gt.log";
        if (!fs::exists(log)) throw IoError(log.string() + ": missing");
        std::map<PairKey, PairInfo> info;
        if (fs::exists(sdir / "pairs.csv")) {
            info = read_pairs_csv(sdir / "pairs.csv");
        } else if (fs::exists(sdir / "gt_overlap.log")) {
            for (const auto& o : io::read_gt_overlap(sdir / "gt_overlap.log")) {
                info[{o.i, o.j}].overlap = o.overlap;
            }
        }
        for (const auto& e : io::read_gt_log(log)) {
            FragmentPair p;
            p.scene = scene;
            p.i = e.i;
            p.j = e.j;
            p.T_gt = e.T;
            if (auto it = info.find({e.i, e.j}); it != info.end()) {
                p.overlap = it->second.overlap;
                p.repeated = it->second.repeated;
            }
            p.src_cloud = fragment_path(scene, e.j);
            p.tgt_cloud = fragment_path(scene, e.i);
            // PNG as 3DMatch's RGB-D frames and our generator write it; JPEG as 7-Scenes ships.
            for (auto [k, image] : {std::pair{e.j, &p.src_image}, std::pair{e.i, &p.tgt_image}}) {
                for (const char* ext : {".color.png", ".color.jpg"}) {
                    const fs::path img =
                        root_ / "fragments" / scene / ("cloud_bin_" + std::to_string(k) + ext);
                    if (fs::exists(img)) {
                        *image = img;
                        break;
                    }
                }
            }
            if (options_.with_images_only && (p.src_image.empty() || p.tgt_image.empty())) {
                continue;
            }
            pairs_.push_back(std::move(p));
            if (options_.max_pairs && pairs_.size() >= options_.max_pairs) return;
        }
    }
}

fs::path FragmentDataset::fragment_path(const std::string& scene, int k) const {
    const fs::path stem = root_ / "fragments" / scene / ("cloud_bin_" + std::to_string(k));
    // .ply as distributed; .pcd for fragments users keep in Open3D's/PCL's format (e.g. the MAC
    // demo's full-resolution redkitchen clouds). A missing file is reported as the .ply.
    fs::path ply = stem, pcd = stem;
    ply += ".ply";
    pcd += ".pcd";
    return !fs::exists(ply) && fs::exists(pcd) ? pcd : ply;
}

std::vector<std::string> FragmentDataset::benchmarks(const fs::path& root) {
    std::vector<std::string> out;
    if (!fs::is_directory(root / "benchmarks")) return out;
    for (const auto& e : fs::directory_iterator(root / "benchmarks")) {
        if (e.is_directory()) out.push_back(e.path().filename().string());
    }
    std::sort(out.begin(), out.end());
    return out;
}

fs::path resolve_split(const fs::path& root, const std::string& split) {
    if (fs::exists(root / "dataset.json")) {
        const fs::path dir = root / split;
        if (!fs::is_directory(dir)) {
            throw IoError(dir.string() + ": the dataset has no split '" + split + "'");
        }
        return dir;
    }
    return root;
}

}  // namespace gmf::data
