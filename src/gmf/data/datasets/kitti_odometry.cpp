// SPDX-License-Identifier: MIT
#include "gmf/data/datasets/kitti_odometry.hpp"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <map>

#include "gmf/core/error.hpp"
#include "gmf/core/progress.hpp"
#include "gmf/core/transform.hpp"
#include "gmf/estimators/icp.hpp"
#include "gmf/geometry/camera.hpp"
#include "gmf/geometry/voxel.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/detail/text.hpp"
#include "gmf/io/image.hpp"

namespace fs = std::filesystem;

namespace gmf::data {

namespace {

std::string two_digits(int id) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%02d", id);
    return buf;
}

std::string six_digits(int frame) {
    char buf[16];
    std::snprintf(buf, sizeof buf, "%06d", frame);
    return buf;
}

// The frame numbers of ROOT/sequences/XX/velodyne/NNNNNN.bin, sorted. Other file types are
// ignored; a .bin whose name is not six digits is an error, since scan_path() could not find it.
std::vector<int> list_scans(const fs::path& velodyne_dir) {
    if (!fs::is_directory(velodyne_dir)) {
        throw IoError(velodyne_dir.string() + ": no velodyne folder (expected NNNNNN.bin scans)");
    }
    std::vector<int> frames;
    for (const auto& entry : fs::directory_iterator(velodyne_dir)) {
        const fs::path& p = entry.path();
        if (p.extension() != ".bin") continue;
        const std::string stem = p.stem().string();
        const bool digits = stem.size() == 6 && std::all_of(stem.begin(), stem.end(), [](char c) {
                                return c >= '0' && c <= '9';
                            });
        if (!digits) {
            throw FormatError(p.string() + ": a scan name must be six digits (NNNNNN.bin)");
        }
        frames.push_back(std::stoi(stem));
    }
    if (frames.empty()) throw IoError(velodyne_dir.string() + ": no NNNNNN.bin scan");
    std::sort(frames.begin(), frames.end());
    return frames;
}

Eigen::Matrix4d odometry_transform(const Eigen::Matrix4d& Tr, const Eigen::Matrix4d& pose_src,
                                   const Eigen::Matrix4d& pose_tgt) {
    // General inverses, as the references (np.linalg.inv): Tr and the poses are printed with a
    // few digits, so their rotations are orthonormal only to ~1e-7.
    return Tr.inverse() * pose_tgt.inverse() * pose_src * Tr;
}

std::string cache_header(int sequence, const KittiOdometryOptions& o) {
    using io::detail::format_double;
    return "# gmf KITTI odometry ICP ground truth v1\nsequence " + std::to_string(sequence) +
           " voxel " + format_double(o.icp_voxel_size) + " max_distance " +
           format_double(o.icp_max_correspondence_distance) + " max_iterations " +
           std::to_string(o.icp_max_iterations) + " point_to_point 1\n";
}

struct CacheRow {
    int src = -1, tgt = -1;
    std::uintmax_t src_bytes = 0, tgt_bytes = 0;
    double fitness = -1.0;
    Eigen::Matrix4d T_odometry, T_gt;
};

std::uintmax_t file_bytes(const fs::path& p) {
    std::error_code ec;
    const auto n = fs::file_size(p, ec);
    return ec ? 0 : n;
}

Eigen::Matrix4d from_12(const double* v) {
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) T(r, c) = v[4 * r + c];
    return T;
}

void append_12(std::string* out, const Eigen::Matrix4d& T) {
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 4; ++c) *out += " " + io::detail::format_double(T(r, c));
}

// The rows of a cache file whose header is `header`; false (with a reason) when the file does not
// read back as such a cache.
bool read_cache(const fs::path& path, const std::string& header, std::vector<CacheRow>* rows,
                std::string* why) {
    const std::string text = io::read_file(path);
    if (text.compare(0, header.size(), header) != 0) {
        *why = "made with other ICP settings";
        return false;
    }
    io::detail::LineCursor cur(std::string_view(text).substr(header.size()));
    std::string_view line;
    try {
        while (cur.next_nonblank(&line)) {
            double v[29];
            io::detail::parse_numbers(line, path.string(), cur.line_number(), v, 29, "cache row");
            CacheRow row;
            row.src = int(v[0]);
            row.tgt = int(v[1]);
            row.src_bytes = std::uintmax_t(v[2]);
            row.tgt_bytes = std::uintmax_t(v[3]);
            row.fitness = v[4];
            row.T_odometry = from_12(v + 5);
            row.T_gt = from_12(v + 17);
            rows->push_back(row);
        }
    } catch (const FormatError& e) {
        *why = e.what();
        return false;
    }
    return true;
}

}  // namespace

// --- camera -------------------------------------------------------------------------------------

KittiCamera kitti_image2_camera(const io::KittiCalib& calib, const std::string& name) {
    if (!calib.has_P[2]) throw FormatError(name + ": no P2 line (the image_2 camera)");
    if (!calib.has_Tr) throw FormatError(name + ": no Tr line (cam0 <- velodyne)");
    const Eigen::Matrix<double, 3, 4>& P = calib.P[2];
    const double fx = P(0, 0), fy = P(1, 1), cx = P(0, 2), cy = P(1, 2);
    const double tol = 1e-9 * std::max(1.0, std::abs(fx));
    if (!(fx > 0.0) || !(fy > 0.0) || std::abs(P(0, 1)) > tol || std::abs(P(1, 0)) > tol ||
        std::abs(P(2, 0)) > tol || std::abs(P(2, 1)) > tol || std::abs(P(2, 2) - 1.0) > 1e-9) {
        throw FormatError(name + ": P2's left 3x3 is not a rectified K (fx 0 cx; 0 fy cy; 0 0 1)");
    }
    KittiCamera cam;
    cam.intrinsics.width = 0;
    cam.intrinsics.height = 0;
    cam.intrinsics.fx = fx;
    cam.intrinsics.fy = fy;
    cam.intrinsics.cx = cx;
    cam.intrinsics.cy = cy;
    // P2(:, 3) = K b for the offset b of cam2 from cam0 (rectified: no rotation between them).
    const double bz = P(2, 3);
    const Eigen::Vector3d b((P(0, 3) - cx * bz) / fx, (P(1, 3) - cy * bz) / fy, bz);
    cam.T_cam_velo = make_transform(Eigen::Matrix3d::Identity(), b) * calib.Tr_velo_to_cam;
    return cam;
}

ImageProjection project_to_image2(const KittiCamera& camera, const Eigen::Vector3d& p_velo) {
    ImageProjection out;
    const Eigen::Vector3d p = camera.T_cam_velo.topLeftCorner<3, 3>() * p_velo +
                              camera.T_cam_velo.topRightCorner<3, 1>();
    out.depth = p.z();
    if (!(out.depth > 0.0)) return out;
    const PinholeIntrinsics& K = camera.intrinsics;
    out.uv = Eigen::Vector2d(K.fx * p.x() / p.z() + K.cx, K.fy * p.y() / p.z() + K.cy);
    if (K.width > 0 && K.height > 0) {
        Eigen::Vector2d uv;
        out.in_image = geometry::project(K, p, &uv);
    } else {
        out.in_image = true;
    }
    return out;
}

// --- options and the pair rule --------------------------------------------------------------------

void KittiOdometryOptions::validate() const {
    if (sequences.empty()) kitti_split_sequences(split);  // throws for an unknown split
    for (int s : sequences) {
        if (s < 0 || s > 99) {
            throw InvalidArgument("KittiOdometryOptions.sequences: " + std::to_string(s) +
                                  " is not a two-digit KITTI sequence (0..99)");
        }
    }
    if (!(min_distance >= 0.0) || !std::isfinite(min_distance)) {
        throw InvalidArgument("KittiOdometryOptions.min_distance = " +
                              std::to_string(min_distance) + ": must be finite and >= 0");
    }
    if (window < 1) {
        throw InvalidArgument("KittiOdometryOptions.window = " + std::to_string(window) +
                              ": must be >= 1");
    }
    if (refine_with_icp) {
        if (!(icp_voxel_size > 0.0) || !std::isfinite(icp_voxel_size)) {
            throw InvalidArgument("KittiOdometryOptions.icp_voxel_size = " +
                                  std::to_string(icp_voxel_size) + ": must be finite and > 0");
        }
        estimators::ICPOptions icp;
        icp.max_correspondence_distance = icp_max_correspondence_distance;
        icp.max_iterations = icp_max_iterations;
        icp.point_to_plane = false;
        try {
            icp.validate();
        } catch (const InvalidArgument& e) {
            throw InvalidArgument(std::string("KittiOdometryOptions (icp_*): ") + e.what());
        }
    }
}

Eigen::Matrix4d kitti_reference_velo_to_cam() {
    // FCGF lib/data_loaders.py, DGR dataloader/kitti_loader.py (velo2cam) and PointDSC
    // misc/cal_fcgf.py: rotation row-major, then translation.
    Eigen::Matrix3d R;
    R << 7.533745e-03, -9.999714e-01, -6.166020e-04, 1.480249e-02, 7.280733e-04, -9.998902e-01,
        9.998621e-01, 7.523790e-03, 1.480755e-02;
    return make_transform(R, Eigen::Vector3d(-4.069766e-03, -7.631618e-02, -2.717806e-01));
}

std::vector<int> kitti_split_sequences(const std::string& split) {
    // FCGF config/{train,val,test}_kitti.txt (DGR dataloader/split/ has the same lists).
    if (split == "train") return {0, 1, 2, 3, 4, 5};
    if (split == "val") return {6, 7};
    if (split == "test") return {8, 9, 10};
    throw InvalidArgument("KITTI split '" + split + "': expected train (00-05), val (06-07) or " +
                          "test (08-10)");
}

std::vector<std::pair<int, int>> kitti_reference_pairs(const std::vector<Eigen::Matrix4d>& poses,
                                                       int first, int count, double min_distance,
                                                       int window) {
    // The rule of FCGF lib/data_loaders.py KITTINMPairDataset and DGR dataloader/kitti_loader.py
    // KITTINMPairDataset (MIN_DIST = 10), which follow 3DFeat-Net's process_kitti_data.m:
    // starting at the first scan, find the first frame within `window` frames (the current one
    // included) whose cam0 position is strictly more than min_distance away; the pair is the
    // current frame and the frame just BEFORE that one (so the pair is at most min_distance
    // apart), and the search continues right after the paired frame. When no frame in the window
    // is far enough, the search moves on by one frame. If the first far frame is the next one,
    // the references pair a frame with itself; so does this (it cannot happen at KITTI's speeds).
    // One deviation: the references search the window over all poses and hang when the frame
    // found has no scan; here the window stops at the last scan, which gives the same pairs
    // whenever poses and scans agree in number (as distributed).
    if (first < 0 || count < 0 || std::size_t(first) + std::size_t(count) > poses.size()) {
        throw InvalidArgument("kitti_reference_pairs: frames " + std::to_string(first) + " + " +
                              std::to_string(count) + " need more than the " +
                              std::to_string(poses.size()) + " poses given");
    }
    std::vector<std::pair<int, int>> pairs;
    const int end = first + count;
    int curr = first;
    while (curr < end) {
        const Eigen::Vector3d c = poses[curr].topRightCorner<3, 1>();
        const int stop = int(std::min<long long>((long long)curr + window, end));
        int far = -1;
        for (int k = curr; k < stop; ++k) {
            if ((poses[k].topRightCorner<3, 1>() - c).norm() > min_distance) {
                far = k;
                break;
            }
        }
        if (far < 0) {
            ++curr;
            continue;
        }
        pairs.emplace_back(curr, far - 1);
        curr = far;
    }
    return pairs;
}

// --- dataset -------------------------------------------------------------------------------------

KittiOdometryDataset::KittiOdometryDataset(fs::path root, KittiOdometryOptions options)
    : root_(std::move(root)), options_(std::move(options)) {
    options_.validate();
    const std::vector<int> ids =
        options_.sequences.empty() ? kitti_split_sequences(options_.split) : options_.sequences;
    if (!fs::is_directory(root_ / "sequences")) {
        throw IoError(root_.string() + ": no sequences/ folder (expected the KITTI odometry layout " +
                      "ROOT/sequences/XX/velodyne/NNNNNN.bin, ROOT/poses/XX.txt)");
    }
    for (int id : ids) {
        KittiSequence seq;
        seq.id = id;
        seq.dir = root_ / "sequences" / two_digits(id);
        if (!fs::is_directory(seq.dir)) {
            throw IoError(seq.dir.string() + ": no such sequence folder (sequence " +
                          two_digits(id) + " of the " +
                          (options_.sequences.empty() ? "'" + options_.split + "' split" :
                                                        std::string("options")) +
                          ")");
        }
        const std::vector<int> frames = list_scans(seq.dir / "velodyne");
        seq.first_frame = frames.front();
        seq.num_frames = int(frames.size());
        for (std::size_t k = 0; k < frames.size(); ++k) {
            // The references index the poses by frame number and end the pair search at the first
            // missing scan; a gap would silently cut the sequence short there.
            if (frames[k] != seq.first_frame + int(k)) {
                throw FormatError(scan_path(id, seq.first_frame + int(k)).string() +
                                  ": missing (the scans must be consecutive; " +
                                  six_digits(frames[k]) + ".bin follows)");
            }
        }
        const fs::path calib_path = seq.dir / "calib.txt";
        if (!fs::is_regular_file(calib_path)) {
            throw IoError(calib_path.string() + ": missing (needed for Tr, velodyne -> cam0)");
        }
        seq.calib = io::read_kitti_calib(calib_path);
        if (!seq.calib.has_Tr) {
            throw FormatError(calib_path.string() + ": no Tr line (cam0 <- velodyne)");
        }
        if (seq.calib.has_P[2]) {
            seq.camera = kitti_image2_camera(seq.calib, calib_path.string());
            seq.has_camera = true;
        } else if (options_.require_images) {
            throw FormatError(calib_path.string() + ": no P2 line, needed for the image_2 camera");
        }
        const fs::path poses_path = root_ / "poses" / (two_digits(id) + ".txt");
        if (!fs::is_regular_file(poses_path)) {
            throw IoError(poses_path.string() + ": missing (the cam0 poses of sequence " +
                          two_digits(id) + ")");
        }
        seq.poses = io::read_kitti_poses(poses_path);
        const int last = seq.first_frame + seq.num_frames - 1;
        if (seq.poses.size() < std::size_t(last) + 1) {
            throw FormatError(poses_path.string() + ": " + std::to_string(seq.poses.size()) +
                              " poses, fewer than the " + std::to_string(last + 1) +
                              " frames up to " + scan_path(id, last).string());
        }
        sequences_.push_back(std::move(seq));
    }

    for (KittiSequence& seq : sequences_) {
        const std::size_t begin = pairs_.size();
        for (const auto& [s, t] : kitti_reference_pairs(seq.poses, seq.first_frame, seq.num_frames,
                                                        options_.min_distance, options_.window)) {
            if (options_.drop_reference_exclusions && seq.id == 8 && s == 15 && t == 58) continue;
            KittiPair p;
            p.sequence = seq.id;
            p.src_frame = s;
            p.tgt_frame = t;
            p.T_odometry = odometry_transform(options_.reference_velo_to_cam ?
                                                  kitti_reference_velo_to_cam() :
                                                  seq.calib.Tr_velo_to_cam,
                                              seq.poses[s], seq.poses[t]);
            p.T_gt = p.T_odometry;
            p.src_scan = scan_path(seq.id, s);
            p.tgt_scan = scan_path(seq.id, t);
            for (const fs::path* scan : {&p.src_scan, &p.tgt_scan}) {
                if (file_bytes(*scan) == 0) {
                    throw FormatError(scan->string() + ": 0 points (an empty scan cannot be paired)");
                }
            }
            const fs::path si = image_path(seq.id, s), ti = image_path(seq.id, t);
            for (const fs::path& im : {si, ti}) {
                if (options_.require_images && !fs::is_regular_file(im)) {
                    throw IoError(im.string() + ": missing (images are required)");
                }
            }
            if (fs::is_regular_file(si)) p.src_image = si;
            if (fs::is_regular_file(ti)) p.tgt_image = ti;
            pairs_.push_back(std::move(p));
        }
        // The image size, for project_to_image2's bounds: read from the first paired image.
        if (seq.has_camera) {
            for (std::size_t k = begin; k < pairs_.size(); ++k) {
                if (pairs_[k].src_image.empty()) continue;
                const ColorImage im = io::read_color_image(pairs_[k].src_image);
                seq.camera.intrinsics.width = im.width;
                seq.camera.intrinsics.height = im.height;
                break;
            }
        }
    }

    if (options_.refine_with_icp) {
        for (const KittiSequence& seq : sequences_) {
            std::vector<KittiPair*> mine;
            for (KittiPair& p : pairs_) {
                if (p.sequence == seq.id) mine.push_back(&p);
            }
            if (!mine.empty()) refine_sequence(seq, mine);
        }
    }
}

void KittiOdometryDataset::refine_sequence(const KittiSequence& seq,
                                           std::vector<KittiPair*>& pairs) const {
    const std::string header = cache_header(seq.id, options_);
    const fs::path cache_path = options_.cache_dir.empty() ?
                                    fs::path() :
                                    options_.cache_dir / ("icp_" + two_digits(seq.id) + ".txt");
    if (!cache_path.empty() && fs::is_regular_file(cache_path)) {
        std::vector<CacheRow> rows;
        std::string why;
        bool ok = read_cache(cache_path, header, &rows, &why);
        if (ok && rows.size() != pairs.size()) {
            ok = false;
            why = std::to_string(rows.size()) + " pairs, not " + std::to_string(pairs.size());
        }
        for (std::size_t k = 0; ok && k < pairs.size(); ++k) {
            const KittiPair& p = *pairs[k];
            const CacheRow& r = rows[k];
            if (r.src != p.src_frame || r.tgt != p.tgt_frame ||
                r.src_bytes != file_bytes(p.src_scan) || r.tgt_bytes != file_bytes(p.tgt_scan) ||
                !((r.T_odometry - p.T_odometry).cwiseAbs().maxCoeff() <= 1e-12) ||
                !r.T_gt.allFinite()) {
                ok = false;
                why = "pair " + std::to_string(k) + " (" + std::to_string(r.src) + ", " +
                      std::to_string(r.tgt) + ") differs from the dataset's";
            }
        }
        if (ok) {
            for (std::size_t k = 0; k < pairs.size(); ++k) {
                pairs[k]->T_gt = rows[k].T_gt;
                pairs[k]->icp_fitness = rows[k].fitness;
            }
            return;
        }
        if (options_.progress) {
            std::cerr << cache_path.string() << ": stale (" << why << "), recomputing\n";
        }
    }

    estimators::ICPOptions icp;
    icp.point_to_plane = false;
    icp.max_correspondence_distance = options_.icp_max_correspondence_distance;
    icp.max_iterations = options_.icp_max_iterations;
    Progress bar("kitti icp " + two_digits(seq.id), pairs.size(), options_.progress);
    for (KittiPair* p : pairs) {
        const PointCloud src = geometry::voxel_down_sample(load_scan(seq.id, p->src_frame),
                                                           options_.icp_voxel_size);
        const PointCloud tgt = geometry::voxel_down_sample(load_scan(seq.id, p->tgt_frame),
                                                           options_.icp_voxel_size);
        // Open3D's ICP from init T_odometry equals the references' ICP from identity on the
        // source moved by T_odometry, composed as T_icp * T_odometry. (FCGF and DGR compose it
        // as T_odometry * T_icp, which is exact only when the two commute; the difference is
        // second order in the small correction.)
        const estimators::RegistrationResult r = estimators::icp_refine(src, tgt, p->T_odometry, icp);
        if (r.valid) {
            p->T_gt = r.T_tgt_src;
            p->icp_fitness = double(r.num_inliers) / double(src.size());
        } else {
            // No overlap within the threshold at the odometry transform: keep it, fitness 0.
            p->T_gt = p->T_odometry;
            p->icp_fitness = 0.0;
        }
        bar.tick();
    }
    bar.finish();

    if (cache_path.empty()) return;
    std::string out = header;
    for (const KittiPair* p : pairs) {
        out += std::to_string(p->src_frame) + " " + std::to_string(p->tgt_frame) + " " +
               std::to_string(file_bytes(p->src_scan)) + " " +
               std::to_string(file_bytes(p->tgt_scan)) + " " +
               io::detail::format_double(p->icp_fitness);
        append_12(&out, p->T_odometry);
        append_12(&out, p->T_gt);
        out += "\n";
    }
    std::error_code ec;
    fs::create_directories(options_.cache_dir, ec);
    if (ec) throw IoError(options_.cache_dir.string() + ": cannot create the ICP cache folder");
    io::write_file_atomic(cache_path, out);
}

const KittiSequence& KittiOdometryDataset::sequence(int id) const {
    for (const KittiSequence& s : sequences_) {
        if (s.id == id) return s;
    }
    throw InvalidArgument("KittiOdometryDataset: sequence " + two_digits(id) + " is not loaded");
}

fs::path KittiOdometryDataset::scan_path(int sequence, int frame) const {
    return root_ / "sequences" / two_digits(sequence) / "velodyne" / (six_digits(frame) + ".bin");
}

fs::path KittiOdometryDataset::image_path(int sequence, int frame) const {
    return root_ / "sequences" / two_digits(sequence) / "image_2" / (six_digits(frame) + ".png");
}

PointCloud KittiOdometryDataset::load_scan(int sequence, int frame) const {
    const fs::path path = scan_path(sequence, frame);
    io::KittiScan scan = io::read_kitti_bin(path);
    if (scan.cloud.empty()) throw FormatError(path.string() + ": 0 points");
    return std::move(scan.cloud);
}

ColorImage KittiOdometryDataset::load_image(int sequence, int frame) const {
    return io::read_color_image(image_path(sequence, frame));
}

}  // namespace gmf::data
