// SPDX-License-Identifier: MIT
#include "gmf/data/datasets/descriptor_cache.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <regex>
#include <tuple>

#include "gmf/core/error.hpp"
#include "gmf/io/npz.hpp"

namespace fs = std::filesystem;

namespace gmf::data {

namespace {

[[noreturn]] void fail(const fs::path& path, const std::string& what) {
    throw FormatError(path.string() + ": " + what);
}

PointCloud cloud_of(const io::NpyArray& a) {
    const Eigen::MatrixXf m = a.to_matrix_f(3);
    PointCloud c;
    c.points.reserve(std::size_t(m.rows()));
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
        const Eigen::Vector3d p = m.row(i).cast<double>().transpose();
        if (!p.allFinite()) fail(a.name, "row " + std::to_string(i) + " is not finite");
        c.points.push_back(p);
    }
    return c;
}

// Checks and converts one (points, features) pair of arrays of an archive.
DescriptorFrame frame_of(const io::NpzArchive& npz, const std::string& xyz_key,
                         const std::string& cloud_key, const std::string& feature_key,
                         const DescriptorCacheOptions& options, const fs::path& path) {
    DescriptorFrame f;
    f.path = path;
    const io::NpyArray& feat = npz.at(feature_key);
    if (feat.ndim() < 2) fail(feat.name, "expected N x D descriptors, got shape " + feat.shape_string());
    const Eigen::MatrixXf m = feat.to_matrix_f();
    if (m.rows() == 0 || m.cols() == 0) {
        fail(feat.name, "no descriptors (shape " + feat.shape_string() + ")");
    }
    f.features = m;
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
        if (!f.features.row(i).allFinite()) {
            fail(feat.name, "descriptor row " + std::to_string(i) + " is not finite");
        }
    }
    const bool has_xyz = npz.contains(xyz_key);
    if (!has_xyz && (cloud_key.empty() || !npz.contains(cloud_key))) {
        npz.at(xyz_key);  // throws, listing the keys that are there
    }
    f.keypoints = cloud_of(npz.at(has_xyz ? xyz_key : cloud_key));
    if (has_xyz && !cloud_key.empty() && npz.contains(cloud_key)) f.cloud = cloud_of(npz.at(cloud_key));
    if (Eigen::Index(f.keypoints.size()) != m.rows()) {
        fail(path, "'" + (has_xyz ? xyz_key : cloud_key) + "' has " +
                       std::to_string(f.keypoints.size()) + " points but '" + feature_key +
                       "' has " + std::to_string(m.rows()) + " descriptors");
    }
    if (options.l2_normalize) {
        for (Eigen::Index i = 0; i < m.rows(); ++i) {
            f.features.row(i) /= f.features.row(i).norm() + 1e-6f;
        }
    }
    return f;
}

io::NpyArray points_array(const PointCloud& c) {
    Eigen::MatrixXf m(Eigen::Index(c.size()), 3);
    for (std::size_t i = 0; i < c.size(); ++i) m.row(Eigen::Index(i)) = c.points[i].cast<float>().transpose();
    return io::NpyArray::from_matrix(m);
}

void check_frame(const DescriptorFrame& f, const std::string& what) {
    if (f.features.rows() == 0 || f.features.cols() == 0 ||
        Eigen::Index(f.keypoints.size()) != f.features.rows()) {
        throw InvalidArgument(what + ": descriptor frame with " + std::to_string(f.keypoints.size()) +
                              " keypoints and " + std::to_string(f.features.rows()) + " x " +
                              std::to_string(f.features.cols()) + " features");
    }
}

// "cloud_bin_<k>_<kind>.npz" -> k, or -1.
int fragment_index(const std::string& file, const std::string& kind) {
    const std::string prefix = "cloud_bin_", suffix = "_" + kind + ".npz";
    if (file.size() <= prefix.size() + suffix.size() || file.rfind(prefix, 0) != 0 ||
        file.compare(file.size() - suffix.size(), suffix.size(), suffix) != 0) {
        return -1;
    }
    const std::string digits = file.substr(prefix.size(), file.size() - prefix.size() - suffix.size());
    if (digits.empty() || digits.size() > 9 ||
        !std::all_of(digits.begin(), digits.end(), [](unsigned char c) { return std::isdigit(c); })) {
        return -1;
    }
    return std::stoi(digits);
}

// The entries of a folder; IoError (not std::filesystem_error) when it cannot be listed.
std::vector<fs::directory_entry> list_folder(const fs::path& folder) {
    std::error_code ec;
    std::vector<fs::directory_entry> out;
    for (fs::directory_iterator it(folder, ec), end; !ec && it != end; it.increment(ec)) out.push_back(*it);
    if (ec) throw IoError(folder.string() + ": cannot list (" + ec.message() + ")");
    return out;
}

}  // namespace

std::string to_string(DescriptorKind kind) { return kind == DescriptorKind::FPFH ? "fpfh" : "fcgf"; }

DescriptorKind parse_descriptor_kind(const std::string& text) {
    std::string t = text;
    std::transform(t.begin(), t.end(), t.begin(), [](unsigned char c) { return char(std::tolower(c)); });
    if (t == "fpfh") return DescriptorKind::FPFH;
    if (t == "fcgf") return DescriptorKind::FCGF;
    throw InvalidArgument("descriptor kind '" + text + "': expected fpfh or fcgf");
}

DescriptorFrame read_descriptor_file(const fs::path& path, const DescriptorCacheOptions& options) {
    return frame_of(io::read_npz(path), "xyz", "points", "feature", options, path);
}

void write_descriptor_file(const fs::path& path, const DescriptorFrame& frame) {
    check_frame(frame, path.string());
    std::vector<std::pair<std::string, io::NpyArray>> arrays;
    if (!frame.cloud.empty()) arrays.emplace_back("points", points_array(frame.cloud));
    arrays.emplace_back("xyz", points_array(frame.keypoints));
    arrays.emplace_back("feature", io::NpyArray::from_matrix(Eigen::MatrixXf(frame.features)));
    io::write_npz(path, arrays);
}

DescriptorCache::DescriptorCache(fs::path dir, DescriptorKind kind, DescriptorCacheOptions options)
    : dir_(std::move(dir)), kind_(kind), options_(options), scene_dims_(std::make_shared<SceneDims>()) {
    if (!fs::is_directory(dir_)) {
        throw IoError(dir_.string() + ": no such descriptor cache folder (expected " +
                      "<dir>/<scene>/cloud_bin_<k>_" + to_string(kind_) + ".npz)");
    }
}

fs::path DescriptorCache::path(const std::string& scene, int k) const {
    return dir_ / scene / ("cloud_bin_" + std::to_string(k) + "_" + to_string(kind_) + ".npz");
}

bool DescriptorCache::contains(const std::string& scene, int k) const {
    return fs::is_regular_file(path(scene, k));
}

std::vector<int> DescriptorCache::fragments(const std::string& scene) const {
    std::vector<int> out;
    std::error_code ec;
    const fs::path folder = dir_ / scene;
    if (!fs::is_directory(folder, ec)) return out;
    for (const auto& e : list_folder(folder)) {
        const int k = fragment_index(e.path().filename().string(), to_string(kind_));
        std::error_code ec2;
        if (k >= 0 && e.is_regular_file(ec2)) out.push_back(k);
    }
    std::sort(out.begin(), out.end());
    return out;
}

DescriptorFrame DescriptorCache::load(const std::string& scene, int k) const {
    const fs::path p = path(scene, k);
    DescriptorFrame f = read_descriptor_file(p, options_);
    std::lock_guard<std::mutex> lock(scene_dims_->mutex);
    const auto [it, inserted] = scene_dims_->dims.emplace(scene, std::make_pair(f.features.cols(), p));
    if (!inserted && it->second.first != f.features.cols()) {
        fail(p, "descriptors have D = " + std::to_string(f.features.cols()) + ", but " +
                    it->second.second.string() + " of the same scene has D = " +
                    std::to_string(it->second.first));
    }
    return f;
}

std::vector<DescriptorKind> descriptor_kinds_present(const fs::path& dir, const std::string& scene) {
    std::vector<DescriptorKind> out;
    std::error_code ec;
    const fs::path folder = dir / scene;
    if (!fs::is_directory(folder, ec)) return out;
    bool found[2] = {false, false};
    for (const auto& e : list_folder(folder)) {
        const std::string name = e.path().filename().string();
        found[0] |= fragment_index(name, "fpfh") >= 0;
        found[1] |= fragment_index(name, "fcgf") >= 0;
    }
    if (found[0]) out.push_back(DescriptorKind::FPFH);
    if (found[1]) out.push_back(DescriptorKind::FCGF);
    return out;
}

KittiPairCache read_kitti_pair_cache(const fs::path& path, const DescriptorCacheOptions& options) {
    const io::NpzArchive npz = io::read_npz(path);
    KittiPairCache pair;
    pair.path = path;
    pair.source = frame_of(npz, "xyz0", "", "features0", options, path);
    pair.target = frame_of(npz, "xyz1", "", "features1", options, path);
    if (pair.source.features.cols() != pair.target.features.cols()) {
        fail(path, "features0 has D = " + std::to_string(pair.source.features.cols()) +
                       " but features1 has D = " + std::to_string(pair.target.features.cols()));
    }
    const io::NpyArray& T = npz.at("gt_trans");
    if (T.shape != std::vector<std::size_t>{4, 4}) {
        fail(T.name, "expected a 4 x 4 transform, got shape " + T.shape_string());
    }
    pair.T_tgt_src = T.to_matrix_d(4);
    if (!pair.T_tgt_src.allFinite()) fail(T.name, "transform is not finite");
    static const std::regex kName(R"(drive(\d{1,6})-pair(\d{1,9})_(\d{1,9})\.npz)");
    std::smatch m;
    const std::string file = path.filename().string();
    if (std::regex_match(file, m, kName)) {
        pair.drive = std::stoi(m[1]);
        pair.t0 = std::stoi(m[2]);
        pair.t1 = std::stoi(m[3]);
    }
    return pair;
}

void write_kitti_pair_cache(const fs::path& path, const KittiPairCache& pair) {
    check_frame(pair.source, path.string() + " (source)");
    check_frame(pair.target, path.string() + " (target)");
    io::write_npz(path, {{"xyz0", points_array(pair.source.keypoints)},
                         {"xyz1", points_array(pair.target.keypoints)},
                         {"features0", io::NpyArray::from_matrix(Eigen::MatrixXf(pair.source.features))},
                         {"features1", io::NpyArray::from_matrix(Eigen::MatrixXf(pair.target.features))},
                         {"gt_trans", io::NpyArray::from_matrix(Eigen::MatrixXd(pair.T_tgt_src))}});
}

std::vector<fs::path> kitti_pair_caches(const fs::path& root, DescriptorKind kind,
                                        const std::string& split) {
    const fs::path folder = root / (to_string(kind) + "_" + split);
    if (!fs::is_directory(folder)) {
        throw IoError(folder.string() + ": no such folder (PointDSC's KITTI layout is " +
                      "<root>/<kind>_<split>/drive<d>-pair<t0>_<t1>.npz)");
    }
    static const std::regex kName(R"(drive(\d{1,6})-pair(\d{1,9})_(\d{1,9})\.npz)");
    std::vector<std::pair<std::tuple<int, int, int>, fs::path>> found;
    for (const auto& e : list_folder(folder)) {
        std::smatch m;
        const std::string file = e.path().filename().string();
        std::error_code ec2;
        if (e.is_regular_file(ec2) && std::regex_match(file, m, kName)) {
            found.push_back({{std::stoi(m[1]), std::stoi(m[2]), std::stoi(m[3])}, e.path()});
        }
    }
    std::sort(found.begin(), found.end());
    std::vector<fs::path> out;
    for (auto& f : found) out.push_back(std::move(f.second));
    return out;
}

}  // namespace gmf::data
