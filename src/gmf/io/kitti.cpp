// SPDX-License-Identifier: MIT
#include "gmf/io/kitti.hpp"

#include <cmath>

#include "gmf/core/error.hpp"
#include "gmf/io/mapped_file.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/detail/binary.hpp"
#include "gmf/io/detail/text.hpp"

namespace gmf::io {

namespace {

// Fills a 3x4 row-major matrix from 12 numbers.
Eigen::Matrix<double, 3, 4> to_3x4(const double* v) {
    Eigen::Matrix<double, 3, 4> m;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 4; ++c) m(r, c) = v[4 * r + c];
    }
    return m;
}

Eigen::Matrix4d to_4x4(const Eigen::Matrix<double, 3, 4>& m) {
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    T.topRows<3>() = m;
    return T;
}

}  // namespace

KittiScan parse_kitti_bin(std::string_view bytes, const std::string& name) {
    if (bytes.size() % 16 != 0) {
        throw FormatError(name + ": size " + std::to_string(bytes.size()) +
                          " bytes is not a multiple of 16 (float32 x, y, z, reflectance per "
                          "point): truncated or not a KITTI scan");
    }
    const std::size_t n = bytes.size() / 16;
    KittiScan scan;
    scan.cloud.points.resize(n);
    scan.reflectance.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
        const char* p = bytes.data() + 16 * i;
        double v[4];
        for (int k = 0; k < 4; ++k) {
            v[k] = detail::load_scalar(p + 4 * k, detail::ScalarType::kFloat32, false);
        }
        if (!(std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]) &&
              std::isfinite(v[3]))) {
            throw FormatError(name + ": point " + std::to_string(i) +
                              " has a non-finite value (NaN or Inf)");
        }
        scan.cloud.points[i] = Eigen::Vector3d(v[0], v[1], v[2]);
        scan.reflectance[i] = static_cast<float>(v[3]);
    }
    return scan;
}

KittiScan read_kitti_bin(const std::filesystem::path& path) {
    return parse_kitti_bin(MappedFile(path).bytes(), path.string());
}

void write_kitti_bin(const std::filesystem::path& path, const KittiScan& scan) {
    const std::size_t n = scan.cloud.size();
    if (!scan.reflectance.empty() && scan.reflectance.size() != n) {
        throw InvalidArgument(path.string() +
                              ": cannot write: " + std::to_string(scan.reflectance.size()) +
                              " reflectances for " + std::to_string(n) + " points");
    }
    std::string out;
    out.reserve(16 * n);
    for (std::size_t i = 0; i < n; ++i) {
        const float r = scan.reflectance.empty() ? 0.0f : scan.reflectance[i];
        const Eigen::Vector3f p = scan.cloud.points[i].cast<float>();
        if (!p.allFinite() || !std::isfinite(r)) {
            throw InvalidArgument(path.string() + ": cannot write: point " + std::to_string(i) +
                                  " is not finite in float32");
        }
        for (int k = 0; k < 3; ++k) detail::append_scalar(&out, p[k], false);
        detail::append_scalar(&out, r, false);
    }
    write_file_atomic(path, out);
}

KittiCalib parse_kitti_calib(std::string_view text, const std::string& name) {
    KittiCalib calib;
    for (auto& P : calib.P) P.setZero();
    calib.Tr_velo_to_cam.setIdentity();
    detail::LineCursor cur(text);
    std::string_view line;
    while (cur.next_nonblank(&line)) {
        const int ln = cur.line_number();
        const std::size_t colon = line.find(':');
        if (colon == std::string_view::npos) {
            detail::fail(name, ln, "expected 'KEY: numbers', got " + detail::quote(line));
        }
        const std::string_view key = detail::trim(line.substr(0, colon));
        const std::string_view rest = line.substr(colon + 1);
        int p_index = -1;
        if (key.size() == 2 && key[0] == 'P' && key[1] >= '0' && key[1] <= '3') {
            p_index = key[1] - '0';
        } else if (key != "Tr" && key != "Tr_velo_to_cam") {
            continue;  // other calibration entries do not concern the velodyne-camera chain
        }
        double v[12];
        detail::parse_numbers(rest, name, ln, v, 12, std::string(key) + ", 3x4 row-major");
        if (p_index >= 0) {
            if (calib.has_P[p_index])
                detail::fail(name, ln, "second " + std::string(key) + " line");
            calib.P[p_index] = to_3x4(v);
            calib.has_P[p_index] = true;
        } else {
            if (calib.has_Tr) detail::fail(name, ln, "second Tr line");
            calib.Tr_velo_to_cam = to_4x4(to_3x4(v));
            calib.has_Tr = true;
        }
    }
    if (!calib.has_Tr && !calib.has_P[0] && !calib.has_P[1] && !calib.has_P[2] && !calib.has_P[3]) {
        detail::fail(name, 0, "no P0..P3 or Tr line (not a KITTI calib file)");
    }
    return calib;
}

KittiCalib read_kitti_calib(const std::filesystem::path& path) {
    return parse_kitti_calib(MappedFile(path).bytes(), path.string());
}

std::vector<Eigen::Matrix4d> parse_kitti_poses(std::string_view text, const std::string& name) {
    std::vector<Eigen::Matrix4d> poses;
    detail::LineCursor cur(text);
    std::string_view line;
    while (cur.next_nonblank(&line)) {
        double v[12];
        detail::parse_numbers(line, name, cur.line_number(), v, 12,
                              "pose " + std::to_string(poses.size()) + ", 3x4 row-major");
        poses.push_back(to_4x4(to_3x4(v)));
    }
    return poses;
}

std::vector<Eigen::Matrix4d> read_kitti_poses(const std::filesystem::path& path) {
    return parse_kitti_poses(MappedFile(path).bytes(), path.string());
}

void write_kitti_poses(const std::filesystem::path& path,
                       const std::vector<Eigen::Matrix4d>& poses) {
    std::string out;
    for (std::size_t i = 0; i < poses.size(); ++i) {
        if (!poses[i].allFinite()) {
            throw InvalidArgument(path.string() + ": cannot write: pose " + std::to_string(i) +
                                  " is not finite");
        }
        for (int r = 0; r < 3; ++r) {
            for (int c = 0; c < 4; ++c) {
                out += detail::format_double(poses[i](r, c));
                out += (r == 2 && c == 3) ? '\n' : ' ';
            }
        }
    }
    write_file_atomic(path, out);
}

}  // namespace gmf::io
