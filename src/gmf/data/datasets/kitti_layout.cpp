// SPDX-License-Identifier: MIT
#include "gmf/data/datasets/kitti_layout.hpp"

#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "gmf/core/error.hpp"
#include "gmf/core/progress.hpp"
#include "gmf/geometry/voxel.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/ply.hpp"
#include "gmf/io/threedmatch.hpp"

namespace gmf::data {

namespace fs = std::filesystem;

void KittiLayoutOptions::validate() const {
    if (!(voxel_size >= 0) || !std::isfinite(voxel_size)) {
        throw InvalidArgument("KittiLayoutOptions.voxel_size: must be finite and >= 0 (got " +
                              std::to_string(voxel_size) + ")");
    }
}

namespace {

std::string kitti_layout_sequence_name(int id) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%02d", id);
    return buf;
}

std::string kitti_layout_camera_text(const KittiCamera& cam) {
    std::ostringstream s;
    s.precision(17);
    s << "# T_cam2_velo (4x4), then fx fy cx cy width height of image_2\n";
    for (int r = 0; r < 4; ++r) {
        for (int c = 0; c < 4; ++c) s << (c ? " " : "") << cam.T_cam_velo(r, c);
        s << "\n";
    }
    const PinholeIntrinsics& K = cam.intrinsics;
    s << K.fx << " " << K.fy << " " << K.cx << " " << K.cy << " " << K.width << " " << K.height
      << "\n";
    return s.str();
}

// A link keeps the layout small (a KITTI image is ~0.8 MB); a file system without links gets a
// copy. Either appears whole: the link or copy is made under a temporary name and renamed.
void kitti_layout_link_image(const fs::path& image, const fs::path& dst) {
    const fs::path tmp = dst.string() + ".tmp";
    std::error_code ec;
    fs::remove(tmp, ec);
    fs::create_symlink(fs::absolute(image), tmp, ec);
    if (ec) {
        fs::copy_file(image, tmp, fs::copy_options::overwrite_existing, ec);
        if (ec) throw IoError(dst.string() + ": cannot link or copy " + image.string() + ": " + ec.message());
    }
    fs::rename(tmp, dst, ec);
    if (ec) throw IoError(dst.string() + ": cannot rename " + tmp.string() + ": " + ec.message());
}

}  // namespace

KittiLayoutResult write_kitti_layout(const KittiOdometryDataset& dataset, const fs::path& out,
                                     const KittiLayoutOptions& options) {
    options.validate();
    KittiLayoutResult result;
    result.pairs = dataset.pairs().size();

    // Each scan once, however many pairs use it.
    std::map<int, std::set<int>> frames;
    std::map<int, std::vector<io::GtLogEntry>> logs;
    for (const KittiPair& p : dataset.pairs()) {
        frames[p.sequence].insert(p.src_frame);
        frames[p.sequence].insert(p.tgt_frame);
        io::GtLogEntry e;
        e.i = p.tgt_frame;  // gt.log: p_i = T p_j, registered with source j
        e.j = p.src_frame;
        e.T = p.T_gt;
        logs[p.sequence].push_back(e);
    }
    std::size_t total = 0;
    for (const auto& [seq, fs_] : frames) total += fs_.size();

    Progress progress("layout KITTI", total, options.progress);
    for (const auto& [seq, seq_frames] : frames) {
        const KittiSequence& s = dataset.sequence(seq);
        const std::string name = kitti_layout_sequence_name(seq);
        const fs::path dir = out / "fragments" / name;
        fs::create_directories(dir);
        for (int frame : seq_frames) {
            const std::string stem = "cloud_bin_" + std::to_string(frame);
            const fs::path ply = dir / (stem + ".ply");
            if (fs::exists(ply)) {
                ++result.scans_kept;
            } else {
                PointCloud cloud = dataset.load_scan(seq, frame);
                if (options.voxel_size > 0) cloud = geometry::voxel_down_sample(cloud, options.voxel_size);
                io::write_ply(ply, cloud);
                ++result.scans_written;
            }
            if (s.has_camera) {
                io::write_file_atomic(dir / (stem + ".camera.txt"), kitti_layout_camera_text(s.camera));
            }
            const fs::path image = dataset.image_path(seq, frame);
            if (options.images && !image.empty() && fs::exists(image)) {
                const fs::path dst = dir / (stem + ".color.png");
                if (!fs::exists(dst)) kitti_layout_link_image(image, dst);
                ++result.images;
            }
            progress.tick();
        }
        // gt.log's n is the number of scans in the sequence, as in 3DMatch's "number of fragments".
        for (auto& e : logs[seq]) e.n = s.first_frame + s.num_frames;
        const fs::path bench = out / "benchmarks" / "KITTI" / name;
        fs::create_directories(bench);
        io::write_gt_log(bench / "gt.log", logs[seq]);
    }
    progress.finish();
    return result;
}

}  // namespace gmf::data
