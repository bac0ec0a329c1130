// SPDX-License-Identifier: MIT
// Open3D is used here directly (not through geometry/) because its ScalableTSDFVolume is the
// fusion this builder is specified to run; nothing of Open3D leaks into the header.
#include "gmf/data/datasets/rgbd_fragments.hpp"

#include <open3d/camera/PinholeCameraIntrinsic.h>
#include <open3d/geometry/Image.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/RGBDImage.h>
#include <open3d/pipelines/integration/ScalableTSDFVolume.h>

#include <Eigen/LU>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <exception>
#include <map>
#include <nlohmann/json.hpp>
#include <system_error>
#include <tuple>
#include <utility>

#include "gmf/core/error.hpp"
#include "gmf/core/progress.hpp"
#include "gmf/geometry/camera.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/detail/text.hpp"
#include "gmf/io/image.hpp"
#include "gmf/io/ply.hpp"
#include "gmf/io/rgbd.hpp"
#include "gmf/io/threedmatch.hpp"

namespace fs = std::filesystem;

namespace gmf::data {

namespace {

using Json = nlohmann::json;

std::string num(double v) { return io::detail::format_double(v); }

bool is_file(const fs::path& p) {
    std::error_code ec;
    return fs::is_regular_file(p, ec);
}

// The general inverse, not R^T: real 7-Scenes rotations are off orthonormal by up to 2e-4, and
// 3DMatch's getGtInfoLog.m relates poses with inv(), whose gt.log we reproduce.
Eigen::Matrix4d pose_inverse(const Eigen::Matrix4d& T) { return T.inverse(); }

struct FrameFiles {
    fs::path color;  // .color.png or .color.jpg
    bool depth = false;
    bool pose = false;
};

// Every frame-XXXXXX.* of a sequence folder; a frame must have colour, depth and pose.
std::map<int, FrameFiles> scan_sequence(const fs::path& dir) {
    std::error_code ec;
    fs::directory_iterator it(dir, ec);
    if (ec) throw IoError(dir.string() + ": cannot list directory (" + ec.message() + ")");
    std::map<int, FrameFiles> frames;
    for (const auto& entry : it) {
        const std::string name = entry.path().filename().string();
        if (name.rfind("frame-", 0) != 0) continue;
        const std::size_t dot = name.find('.');
        if (dot == std::string::npos) continue;
        const std::string digits = name.substr(6, dot - 6);
        if (digits.empty() || digits.size() > 9 ||
            !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; }))
            continue;
        const int index = std::stoi(digits);
        if (name.substr(0, dot) != io::frame_stem(index)) continue;  // another zero padding
        const std::string suffix = name.substr(dot);
        if (suffix == ".color.png" || (suffix == ".color.jpg" && frames[index].color.empty())) {
            frames[index].color = entry.path();
        } else if (suffix == ".depth.png") {
            frames[index].depth = true;
        } else if (suffix == ".pose.txt") {
            frames[index].pose = true;
        }
    }
    for (auto& [index, f] : frames) {
        const auto missing = [&, i = index](const char* file, const char* what) {
            throw IoError((dir / io::frame_stem(i)).string() + file + ": missing: frame " +
                          std::to_string(i) + " has " + what);
        };
        if (f.color.empty()) missing(".color.png (or .jpg)", "a depth or pose file but no colour");
        if (!f.depth) missing(".depth.png", "a colour image but no depth image");
        if (!f.pose) missing(".pose.txt", "a colour image but no pose");
    }
    return frames;
}

struct Window {
    int k = -1;
    std::string sequence;
    fs::path dir;
    int first = 0, last = 0;  // the window's frame index range [first, last]
    std::vector<int> frames;
    std::vector<fs::path> colors;
};

struct SceneLayout {
    int n = 0;                    // windows over all sequences
    std::vector<Window> windows;  // ascending k: those to build
};

SceneLayout scene_layout(const fs::path& scene, const RgbdFragmentOptions& o) {
    std::vector<fs::path> seqs;
    std::error_code ec;
    fs::directory_iterator it(scene, ec);
    if (ec) throw IoError(scene.string() + ": cannot list the scene folder (" + ec.message() + ")");
    for (const auto& e : it) {
        if (e.is_directory() && e.path().filename().string().rfind("seq-", 0) == 0)
            seqs.push_back(e.path());
    }
    std::sort(seqs.begin(), seqs.end());
    if (seqs.empty()) throw IoError(scene.string() + ": no seq-* folder (3DMatch's RGB-D layout)");
    if (o.max_sequences > 0 && int(seqs.size()) > o.max_sequences) seqs.resize(o.max_sequences);
    std::vector<Window> all;  // all[k]
    const int F = o.frames_per_fragment;
    for (const fs::path& dir : seqs) {
        const auto frames = scan_sequence(dir);
        if (frames.empty()) throw IoError(dir.string() + ": no frame-XXXXXX.depth.png frames");
        for (int w = 0; w <= frames.rbegin()->first / F; ++w) {
            Window win;
            win.k = int(all.size());
            win.sequence = dir.filename().string();
            win.dir = dir;
            win.first = w * F;
            win.last = w * F + F - 1;
            for (auto f = frames.lower_bound(win.first); f != frames.end() && f->first <= win.last;
                 ++f) {
                win.frames.push_back(f->first);
                win.colors.push_back(f->second.color);
            }
            all.push_back(std::move(win));
        }
    }
    SceneLayout out;
    out.n = int(all.size());
    std::vector<int> ks = o.fragments;
    std::sort(ks.begin(), ks.end());
    ks.erase(std::unique(ks.begin(), ks.end()), ks.end());
    for (int k : ks) {
        if (k >= out.n) {
            throw InvalidArgument("RgbdFragmentOptions.fragments: " + std::to_string(k) + ": " +
                                  scene.string() + " has fragments 0.." +
                                  std::to_string(out.n - 1));
        }
        const Window& w = all[std::size_t(k)];
        if (w.frames.empty()) {
            throw InvalidArgument(w.dir.string() + ": fragment " + std::to_string(k) + " (frames " +
                                  std::to_string(w.first) + ".." + std::to_string(w.last) +
                                  ") has no frames");
        }
        out.windows.push_back(w);
    }
    if (ks.empty()) {
        for (Window& w : all) {
            if (!w.frames.empty()) out.windows.push_back(std::move(w));
        }
    }
    return out;
}

struct LoadedFrame {
    Eigen::Matrix4d T_ref_cam;  // camera -> fragment (reference camera) frame
    DepthImage depth;
};

io::RgbdFrame load_frame(const Window& w, int index, const PinholeIntrinsics& K,
                         const RgbdFragmentOptions& o) {
    io::RgbdFrameOptions fo;
    fo.depth_scale = o.depth_scale;
    fo.max_depth = o.depth_trunc;
    io::RgbdFrame f = io::read_rgbd_frame(w.dir, index, fo);
    if (f.depth.width != K.width || f.depth.height != K.height) {
        throw FormatError((w.dir / (io::frame_stem(index) + ".depth.png")).string() + " is " +
                          std::to_string(f.depth.width) + "x" + std::to_string(f.depth.height) +
                          " but the scene's first frame is " + std::to_string(K.width) + "x" +
                          std::to_string(K.height));
    }
    return f;
}

// TSDF-fuses the window's frames in the reference camera's frame; keeps the depths when the image
// rule needs them.
PointCloud fuse_window(const Window& w, const PinholeIntrinsics& K, const RgbdFragmentOptions& o,
                       Eigen::Matrix4d* pose_ref, std::vector<LoadedFrame>* kept) {
    using open3d::pipelines::integration::TSDFVolumeColorType;
    open3d::pipelines::integration::ScalableTSDFVolume volume(
        o.voxel_size, o.sdf_trunc,
        o.with_color ? TSDFVolumeColorType::RGB8 : TSDFVolumeColorType::NoColor,
        o.volume_unit_resolution, o.depth_sampling_stride);
    const open3d::camera::PinholeCameraIntrinsic intrinsic(K.width, K.height, K.fx, K.fy, K.cx,
                                                           K.cy);
    Eigen::Matrix4d world_ref = Eigen::Matrix4d::Identity();
    for (std::size_t n = 0; n < w.frames.size(); ++n) {
        io::RgbdFrame f = load_frame(w, w.frames[n], K, o);
        if (n == 0) {
            *pose_ref = f.pose_cam_to_world;
            world_ref = pose_inverse(f.pose_cam_to_world);
        }
        const Eigen::Matrix4d T_ref_cam = world_ref * f.pose_cam_to_world;
        open3d::geometry::RGBDImage rgbd;
        rgbd.depth_.Prepare(K.width, K.height, 1, 4);
        std::memcpy(rgbd.depth_.data_.data(), f.depth.data.data(), f.depth.data.size() * 4);
        rgbd.color_.Prepare(K.width, K.height, 3, 1);
        std::memcpy(rgbd.color_.data_.data(), f.color.data.data(), f.color.data.size());
        // Open3D's extrinsic maps the volume's frame (here the reference camera) into the camera.
        volume.Integrate(rgbd, intrinsic, pose_inverse(T_ref_cam));
        if (kept) kept->push_back({T_ref_cam, std::move(f.depth)});
    }
    const auto o3d = volume.ExtractPointCloud();
    std::vector<std::size_t> order;
    order.reserve(o3d->points_.size());
    for (std::size_t i = 0; i < o3d->points_.size(); ++i) {
        const Eigen::Vector3d& p = o3d->points_[i];
        if (!p.allFinite()) continue;
        if (o.crop_to_volume &&
            ((p.array() < o.volume_min.array()).any() || (p.array() > o.volume_max.array()).any()))
            continue;
        order.push_back(i);
    }
    // Open3D walks a hash map of volume units; a sorted cloud is the same on every platform.
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        const Eigen::Vector3d &p = o3d->points_[a], &q = o3d->points_[b];
        return std::tie(p.x(), p.y(), p.z()) < std::tie(q.x(), q.y(), q.z());
    });
    PointCloud cloud;
    cloud.points.reserve(order.size());
    for (std::size_t i : order) {
        cloud.points.push_back(o3d->points_[i]);
        if (o.with_color) cloud.colors.push_back(o3d->colors_[i].cwiseMax(0.0).cwiseMin(1.0));
    }
    return cloud;
}

// The index into `frames` of the frame that sees most points (ties: the earliest), and its count.
std::pair<std::size_t, std::size_t> best_coverage(const PointCloud& cloud,
                                                  const std::vector<LoadedFrame>& frames,
                                                  const PinholeIntrinsics& K, double tolerance) {
    std::size_t best = 0, best_count = 0;
    for (std::size_t n = 0; n < frames.size(); ++n) {
        const Eigen::Matrix4d T_cam_ref = pose_inverse(frames[n].T_ref_cam);
        const Eigen::Matrix3d R = T_cam_ref.topLeftCorner<3, 3>();
        const Eigen::Vector3d t = T_cam_ref.topRightCorner<3, 1>();
        std::size_t count = 0;
        for (const Eigen::Vector3d& p : cloud.points) {
            const Eigen::Vector3d q = R * p + t;
            Eigen::Vector2d uv;
            if (!geometry::project(K, q, &uv)) continue;
            const int x = int(std::lround(uv.x())), y = int(std::lround(uv.y()));
            if (x < 0 || y < 0 || x >= K.width || y >= K.height) continue;
            const float d = frames[n].depth.at(x, y);
            if (d > 0.0f && q.z() <= double(d) + tolerance) ++count;
        }
        if (count > best_count) {
            best = n;
            best_count = count;
        }
    }
    return {best, best_count};
}

Json settings_json(const RgbdFragmentOptions& o, const PinholeIntrinsics& K) {
    Json s = {{"fusion", "open3d ScalableTSDFVolume"},
              {"frames_per_fragment", o.frames_per_fragment},
              {"voxel_size", o.voxel_size},
              {"sdf_trunc", o.sdf_trunc},
              {"depth_trunc", o.depth_trunc},
              {"depth_scale", o.depth_scale},
              {"volume_unit_resolution", o.volume_unit_resolution},
              {"depth_sampling_stride", o.depth_sampling_stride},
              {"crop_to_volume", o.crop_to_volume},
              {"volume_min", {o.volume_min.x(), o.volume_min.y(), o.volume_min.z()}},
              {"volume_max", {o.volume_max.x(), o.volume_max.y(), o.volume_max.z()}},
              {"with_color", o.with_color},
              {"image_rule", to_string(o.image_rule)},
              {"intrinsics", {K.width, K.height, K.fx, K.fy, K.cx, K.cy}}};
    if (o.image_rule == FragmentImageRule::kCoverage)
        s["coverage_tolerance"] = o.coverage_tolerance;
    return s;
}

struct Writer {
    std::size_t files = 0;
    void bytes(const fs::path& p, const std::string& b, bool only_if_changed = false) {
        if (only_if_changed && is_file(p) && io::read_file(p) == b) return;
        io::write_file_atomic(p, b);
        ++files;
    }
};

fs::path stem_of(const fs::path& dir, int k) { return dir / ("cloud_bin_" + std::to_string(k)); }
fs::path with(const fs::path& stem, const std::string& suffix) {
    return stem.parent_path() / (stem.filename().string() + suffix);
}

// The fragment's record when an earlier run wrote it with these settings and its files exist.
bool kept_record(const fs::path& stem, const Window& w, const Json& settings, RgbdFragment* out) {
    const fs::path json_path = with(stem, ".json");
    if (!is_file(json_path) || !is_file(with(stem, ".ply")) || !is_file(with(stem, ".pose.txt")))
        return false;
    try {
        const Json j = Json::parse(io::read_file(json_path));
        if (j.at("sequence") != w.sequence || j.at("frames") != Json(w.frames) ||
            j.at("settings") != settings ||
            !is_file(stem.parent_path() / j.at("image").at("file").get<std::string>()))
            return false;
        out->image_frame = j.at("image").at("frame").get<int>();
        out->points = j.at("points").get<std::size_t>();
    } catch (const std::exception&) {
        return false;  // our own record, unreadable: rebuild it
    }
    return true;
}

// Writes cloud, image, pose and (last) the record of one fragment.
// `f` comes with index, sequence and frames set.
void build_one(const Window& w, const PinholeIntrinsics& K, const RgbdFragmentOptions& o,
               const Json& settings, const fs::path& frag_dir, RgbdFragment& f, Writer* writer) {
    const fs::path stem = stem_of(frag_dir, w.k);
    std::error_code ec;
    fs::remove(with(stem, ".json"), ec);  // until the new record lands, the fragment is unfinished
    f.built = true;
    std::vector<LoadedFrame> frames;
    const bool coverage = o.image_rule == FragmentImageRule::kCoverage;
    PointCloud cloud = fuse_window(w, K, o, &f.pose, coverage ? &frames : nullptr);
    if (cloud.empty()) {
        throw FormatError(w.dir.string() + ": fragment " + std::to_string(w.k) +
                          ": TSDF fusion gave no points (every depth invalid, beyond depth_trunc "
                          "or outside the volume)");
    }
    for (auto& p : cloud.points) p = rounded_to_float(p);  // as the file will hold them
    f.points = cloud.size();
    std::size_t image = 0, visible = 0;
    if (coverage) std::tie(image, visible) = best_coverage(cloud, frames, K, o.coverage_tolerance);
    f.image_frame = w.frames[image];
    const fs::path& src = w.colors[image];
    const std::string ext = src.extension().string();  // ".png" or ".jpg"
    const std::string image_name = stem.filename().string() + ".color" + ext;

    io::write_ply(with(stem, ".ply"), cloud);
    ++writer->files;
    writer->bytes(frag_dir / image_name, io::read_file(src));
    // FragmentDataset takes .color.png before .color.jpg: a stale other one would win.
    fs::remove(with(stem, ext == ".png" ? ".color.jpg" : ".color.png"), ec);
    io::write_pose(with(stem, ".pose.txt"), f.pose);
    ++writer->files;
    Json image_json = {{"rule", to_string(o.image_rule)},
                       {"frame", f.image_frame},
                       {"file", image_name},
                       {"source", (fs::path(w.sequence) / src.filename()).string()}};
    if (coverage) image_json["visible_points"] = visible;
    const Json record = {{"format", "gmf-rgbd-fragment"},
                         {"version", 1},
                         {"fragment", w.k},
                         {"sequence", w.sequence},
                         {"window", {w.first, w.last}},
                         {"frames", w.frames},
                         {"reference_frame", w.frames.front()},
                         {"image", image_json},
                         {"points", f.points},
                         {"settings", settings}};
    writer->bytes(with(stem, ".json"), record.dump(2) + "\n");
}

template <class Entry, class Read, class Write, class Same>
void write_entries_if_changed(const fs::path& p, const std::vector<Entry>& entries, Read read,
                              Write write, Same same, Writer* writer) {
    if (is_file(p)) {
        try {
            const auto old = read(p);
            if (old.size() == entries.size() &&
                std::equal(old.begin(), old.end(), entries.begin(), same))
                return;
        } catch (const Error&) {
            // unreadable: rewrite it
        }
    }
    write(p, entries);
    ++writer->files;
}

}  // namespace

std::string to_string(FragmentImageRule rule) {
    return rule == FragmentImageRule::kCoverage ? "coverage" : "reference";
}

FragmentImageRule parse_fragment_image_rule(const std::string& name) {
    if (name == "reference") return FragmentImageRule::kReference;
    if (name == "coverage") return FragmentImageRule::kCoverage;
    throw InvalidArgument("fragment image rule '" + name + "': expected reference or coverage");
}

void RgbdFragmentOptions::validate() const {
    auto fail = [](const std::string& field, const std::string& value, const char* why) {
        throw InvalidArgument("RgbdFragmentOptions." + field + " = " + value + ": " + why);
    };
    using Real = std::pair<const char*, double>;
    for (auto [field, v] :
         {Real{"voxel_size", voxel_size}, Real{"sdf_trunc", sdf_trunc},
          Real{"depth_scale", depth_scale}, Real{"coverage_tolerance", coverage_tolerance},
          Real{"overlap_voxel", overlap_voxel}, Real{"overlap_radius", overlap_radius}}) {
        if (!(v > 0.0 && std::isfinite(v))) fail(field, num(v), "must be finite and > 0");
    }
    if (!(depth_trunc >= 0.0 && std::isfinite(depth_trunc)))
        fail("depth_trunc", num(depth_trunc), "must be finite and >= 0 (0 = no cut)");
    using Int = std::pair<const char*, int>;
    for (auto [field, v] : {Int{"frames_per_fragment", frames_per_fragment},
                            Int{"volume_unit_resolution", volume_unit_resolution},
                            Int{"depth_sampling_stride", depth_sampling_stride}}) {
        if (v < 1) fail(field, std::to_string(v), "must be >= 1");
    }
    if (max_sequences < 0) fail("max_sequences", std::to_string(max_sequences), "must be >= 0");
    if (crop_to_volume && !(volume_min.allFinite() && volume_max.allFinite() &&
                            (volume_min.array() < volume_max.array()).all()))
        fail("volume_min/volume_max", "...", "must be finite with min < max in x, y and z");
    if (!(lomatch_min_overlap >= 0.0 && lomatch_min_overlap <= match_min_overlap &&
          match_min_overlap <= 1.0))
        fail("lomatch_min_overlap/match_min_overlap",
             num(lomatch_min_overlap) + "/" + num(match_min_overlap), "need 0 <= lo <= match <= 1");
    for (int k : fragments) {
        if (k < 0) fail("fragments", std::to_string(k), "must be >= 0");
    }
    shard.validate();
}

RgbdFragmentsResult build_fragments(const fs::path& scene_dir, const fs::path& out_root,
                                    const RgbdFragmentOptions& options) {
    options.validate();
    fs::path scene_path = scene_dir.lexically_normal();
    if (scene_path.filename().empty()) scene_path = scene_path.parent_path();
    RgbdFragmentsResult result;
    result.scene = options.scene_name.empty() ? scene_path.filename().string() : options.scene_name;
    if (result.scene.empty() || result.scene == "." || result.scene == "..")
        throw InvalidArgument(scene_dir.string() + ": cannot name the scene; set scene_name");

    const fs::path intrinsics_path = scene_path / "camera-intrinsics.txt";
    if (!is_file(intrinsics_path))
        throw IoError(intrinsics_path.string() + ": missing (the scene's 3x3 camera intrinsics)");
    const SceneLayout layout = scene_layout(scene_path, options);
    if (layout.windows.empty()) throw IoError(scene_path.string() + ": no frames in any sequence");
    result.n_fragments = layout.n;
    // 3DMatch's intrinsics carry no image size: the first frame's depth image gives it.
    const Window& w0 = layout.windows.front();
    const DepthImage d0 = io::read_depth_png(
        w0.dir / (io::frame_stem(w0.frames.front()) + ".depth.png"), options.depth_scale);
    const PinholeIntrinsics K = io::read_intrinsics(intrinsics_path, d0.width, d0.height);

    const fs::path frag_dir = out_root / "fragments" / result.scene;
    fs::create_directories(frag_dir);
    Writer writer;
    writer.bytes(frag_dir / "camera-intrinsics.txt", io::read_file(intrinsics_path), true);
    const Json settings = settings_json(options, K);

    // One window per thread. Open3D's fusion opens an OpenMP region per 16^3 volume unit and
    // frame, thousands of regions whose fork/join outweighs their work (three redkitchen fragments:
    // 10 s CPU on 2 threads of a loaded 2-core machine, 2.3 s on 1); nested in this loop they run
    // on one thread. Windows are handed out in k order, so once window k has failed every lower
    // window has started, and the error reported is always the lowest failing k's.
    const std::size_t count = layout.windows.size();
    const auto [fuse_begin, fuse_end] = options.shard.block(count);
    std::vector<char> missing(count, 0);  // another shard's window without its fragment yet
    result.fragments.resize(count);
    std::vector<std::exception_ptr> errors(count);
    std::vector<Writer> writers(count);
    std::atomic<int> first_failure{layout.n};
    Progress bar("fragments", count, options.progress);
#pragma omp parallel for schedule(dynamic, 1)
    for (std::ptrdiff_t n = 0; n < std::ptrdiff_t(count); ++n) {
        const Window& w = layout.windows[std::size_t(n)];
        RgbdFragment& f = result.fragments[std::size_t(n)];
        if (w.k > first_failure.load()) continue;
        try {
            f.index = w.k;
            f.sequence = w.sequence;
            f.frames = w.frames;
            if (kept_record(stem_of(frag_dir, w.k), w, settings, &f)) {
                f.pose = io::read_pose(w.dir / (io::frame_stem(w.frames.front()) + ".pose.txt"));
            } else if (std::size_t(n) < fuse_begin || std::size_t(n) >= fuse_end) {
                missing[std::size_t(n)] = 1;
            } else {
                build_one(w, K, options, settings, frag_dir, f, &writers[std::size_t(n)]);
            }
        } catch (...) {
            errors[std::size_t(n)] = std::current_exception();
#pragma omp critical(gmf_rgbd_fragments_failure)
            first_failure = std::min(first_failure.load(), w.k);
        }
#pragma omp critical(gmf_rgbd_fragments_progress)
        bar.tick(1, "cloud_bin_" + std::to_string(w.k));
    }
    bar.finish();
    for (const auto& e : errors) {
        if (e) std::rethrow_exception(e);
    }
    for (std::size_t n = 0; n < count; ++n) {
        writer.files += writers[n].files;
        if (missing[n]) {
            ++result.missing;
        } else {
            ++(result.fragments[n].built ? result.built : result.kept);
        }
    }
    if (result.missing > 0) {
        std::vector<RgbdFragment> present;
        for (std::size_t n = 0; n < count; ++n) {
            if (!missing[n]) present.push_back(std::move(result.fragments[n]));
        }
        result.fragments = std::move(present);
        result.complete = false;
        result.files_written = writer.files;
        return result;
    }

    // Overlaps from the files as written, so a resumed run computes exactly what a fresh one did.
    std::vector<OverlapCloud> clouds;
    clouds.reserve(result.fragments.size());
    for (const RgbdFragment& f : result.fragments) {
        clouds.emplace_back(io::read_ply(with(stem_of(frag_dir, f.index), ".ply")),
                            options.overlap_voxel, options.overlap_radius);
    }
    const std::size_t m = result.fragments.size();
    std::vector<std::pair<std::size_t, std::size_t>> slots;  // of each pair's i and j
    for (std::size_t a = 0; a < m; ++a) {
        for (std::size_t b = a + 1; b < m; ++b) {
            slots.emplace_back(a, b);
            RgbdFragmentPair p;
            p.i = result.fragments[a].index;
            p.j = result.fragments[b].index;
            p.T_i_j = pose_inverse(result.fragments[a].pose) * result.fragments[b].pose;
            result.pairs.push_back(p);
        }
    }
    Progress pair_bar("overlaps", result.pairs.size(), options.progress && !result.pairs.empty());
#pragma omp parallel for schedule(dynamic)
    for (std::ptrdiff_t n = 0; n < std::ptrdiff_t(result.pairs.size()); ++n) {
        RgbdFragmentPair& p = result.pairs[std::size_t(n)];
        const auto [a, b] = slots[std::size_t(n)];
        p.overlap = fragment_overlap(clouds[a], clouds[b], p.T_i_j);
#pragma omp critical(gmf_rgbd_fragments_progress)
        pair_bar.tick();
    }
    pair_bar.finish();

    std::vector<io::GtLogEntry> match, lomatch;
    std::vector<io::OverlapEntry> overlaps;
    for (RgbdFragmentPair& p : result.pairs) {
        const double ov = p.overlap.ratio_i;
        overlaps.push_back({p.i, p.j, ov});
        if (ov > options.match_min_overlap) {
            p.benchmark = "3DMatch";
            match.push_back({p.i, p.j, result.n_fragments, p.T_i_j});
        } else if (ov >= options.lomatch_min_overlap) {
            p.benchmark = "3DLoMatch";
            lomatch.push_back({p.i, p.j, result.n_fragments, p.T_i_j});
        }
    }
    result.match_pairs = match.size();
    result.lomatch_pairs = lomatch.size();
    const auto same_log = [](const io::GtLogEntry& x, const io::GtLogEntry& y) {
        return x.i == y.i && x.j == y.j && x.n == y.n && x.T == y.T;
    };
    const auto same_overlap = [](const io::OverlapEntry& x, const io::OverlapEntry& y) {
        return x.i == y.i && x.j == y.j && x.overlap == y.overlap;
    };
    const std::pair<const char*, const std::vector<io::GtLogEntry>*> benches[] = {
        {"3DMatch", &match}, {"3DLoMatch", &lomatch}};
    for (const auto& [bench, entries] : benches) {
        const fs::path dir = out_root / "benchmarks" / bench / result.scene;
        fs::create_directories(dir);
        write_entries_if_changed(dir / "gt.log", *entries, io::read_gt_log, io::write_gt_log,
                                 same_log, &writer);
        // As in the official benchmarks: one file for both, with every pair i < j.
        write_entries_if_changed(dir / "gt_overlap.log", overlaps, io::read_gt_overlap,
                                 io::write_gt_overlap, same_overlap, &writer);
    }
    result.files_written = writer.files;
    return result;
}

}  // namespace gmf::data
