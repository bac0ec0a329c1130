// SPDX-License-Identifier: MIT
#include "gmf/geometry/point_render.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/geometry/kdtree.hpp"
#include "gmf/geometry/normals.hpp"

namespace gmf::geometry {

void PointRenderOptions::validate() const {
    auto fail = [](const std::string& field, const std::string& why) {
        throw InvalidArgument("PointRenderOptions." + field + ": " + why);
    };
    if (intrinsics.width < 1 || intrinsics.height < 1) fail("intrinsics", "image size must be >= 1");
    if (!(intrinsics.fx > 0) || !(intrinsics.fy > 0) || !std::isfinite(intrinsics.fx) ||
        !std::isfinite(intrinsics.fy) || !std::isfinite(intrinsics.cx) ||
        !std::isfinite(intrinsics.cy)) {
        fail("intrinsics", "fx, fy must be finite and > 0, cx, cy finite");
    }
    if (!(splat_scale > 0) || !std::isfinite(splat_scale)) fail("splat_scale", "must be finite and > 0");
    if (!(ambient >= 0 && ambient <= 1)) fail("ambient", "must lie in [0, 1]");
    for (int c = 0; c < 3; ++c) {
        if (!(background[c] >= 0 && background[c] <= 1)) fail("background", "must lie in [0, 1]");
    }
}

namespace {

// Median nearest-neighbour distance over an evenly strided subset: the splat size only needs the
// cloud's sampling density, and 2000 queries give it to a few percent at any cloud size.
double render_point_spacing(const PointCloud& cloud) {
    if (cloud.size() < 2) return 0.0;
    const KDTree3 tree(cloud.points);
    const std::size_t queries = std::min<std::size_t>(2000, cloud.size());
    const std::size_t stride = cloud.size() / queries;
    std::vector<double> nn;
    nn.reserve(queries);
    std::vector<std::int64_t> idx;
    std::vector<double> d2;
    for (std::size_t q = 0; q < queries; ++q) {
        tree.knn(cloud.points[q * stride], 2, &idx, &d2);
        if (d2.size() == 2) nn.push_back(std::sqrt(d2[1]));
    }
    if (nn.empty()) return 0.0;
    std::nth_element(nn.begin(), nn.begin() + nn.size() / 2, nn.end());
    return nn[nn.size() / 2];
}

std::uint8_t render_to_byte(double v) {
    return static_cast<std::uint8_t>(std::lround(std::clamp(v, 0.0, 1.0) * 255.0));
}

}  // namespace

PointRenderResult render_points(const PointCloud& cloud, const Eigen::Matrix4d& T_cam_cloud,
                                const PointRenderOptions& options) {
    options.validate();
    if (cloud.empty()) throw InvalidArgument("render_points: the cloud is empty");
    validate_point_cloud(cloud, "render_points: cloud");
    if (!T_cam_cloud.allFinite()) throw InvalidArgument("render_points: camera pose is not finite");

    const PinholeIntrinsics& K = options.intrinsics;
    PointRenderResult out;
    out.point_spacing = render_point_spacing(cloud);

    const bool colored = options.use_colors && cloud.has_colors();
    PointCloud shaded;  // only when normals must be estimated
    const std::vector<Eigen::Vector3d>* normals = &cloud.normals;
    if (!colored && !cloud.has_normals()) {
        shaded.points = cloud.points;
        NormalOptions no;
        // Scale-free: about eight sample spacings, the neighbourhood PCA needs to see a surface.
        no.radius = std::max(1e-6, 8.0 * out.point_spacing);
        no.orient_towards = T_cam_cloud.block<3, 3>(0, 0).transpose() *
                            -T_cam_cloud.block<3, 1>(0, 3);  // the camera centre
        estimate_normals(shaded, no);
        normals = &shaded.normals;
    }

    const int W = K.width, H = K.height;
    out.image.width = out.depth.width = W;
    out.image.height = out.depth.height = H;
    out.image.data.assign(std::size_t(W) * H * 3, 0);
    for (std::size_t p = 0; p < std::size_t(W) * H; ++p) {
        for (int c = 0; c < 3; ++c) out.image.data[p * 3 + c] = render_to_byte(options.background[c]);
    }
    out.depth.data.assign(std::size_t(W) * H, 0.0f);

    const Eigen::Matrix3d R = T_cam_cloud.block<3, 3>(0, 0);
    const Eigen::Vector3d t = T_cam_cloud.block<3, 1>(0, 3);
    const double f = 0.5 * (K.fx + K.fy);
    std::size_t behind = 0;
    for (std::size_t i = 0; i < cloud.size(); ++i) {
        const Eigen::Vector3d p = R * cloud.points[i] + t;
        if (!(p.z() > 1e-6)) {
            ++behind;
            continue;
        }
        const double u = K.fx * p.x() / p.z() + K.cx, v = K.fy * p.y() / p.z() + K.cy;
        const double side = std::max(1.0, options.splat_scale * f * out.point_spacing / p.z());
        const int x0 = static_cast<int>(std::floor(u - 0.5 * side + 0.5));
        const int y0 = static_cast<int>(std::floor(v - 0.5 * side + 0.5));
        const int n = static_cast<int>(std::ceil(side));
        if (x0 + n <= 0 || y0 + n <= 0 || x0 >= W || y0 >= H) continue;
        if (u >= -0.5 && u < W - 0.5 && v >= -0.5 && v < H - 0.5) ++out.projected;

        Eigen::Vector3d rgb;
        if (colored) {
            rgb = cloud.colors[i];
        } else {
            const Eigen::Vector3d n_cam = R * (*normals)[i];
            const double lambert = std::abs(n_cam.dot(p.normalized()));
            rgb.setConstant(options.ambient + (1.0 - options.ambient) * lambert);
        }
        const float z = static_cast<float>(p.z());
        for (int y = std::max(0, y0); y < std::min(H, y0 + n); ++y) {
            for (int x = std::max(0, x0); x < std::min(W, x0 + n); ++x) {
                float& d = out.depth.at(x, y);
                if (d != 0.0f && d <= z) continue;  // z-buffer: the nearest point wins
                d = z;
                std::uint8_t* px = out.image.at(x, y);
                for (int c = 0; c < 3; ++c) px[c] = render_to_byte(rgb[c]);
            }
        }
    }
    if (out.projected == 0) {
        throw InvalidArgument("render_points: no point lands in the " + std::to_string(W) + "x" +
                              std::to_string(H) + " image (" + std::to_string(behind) + " of " +
                              std::to_string(cloud.size()) + " behind the camera)");
    }
    std::size_t covered = 0;
    for (float d : out.depth.data) covered += d > 0.0f;
    out.coverage = double(covered) / (double(W) * H);
    return out;
}

Eigen::Matrix4d default_virtual_camera(const PointCloud& cloud, const PinholeIntrinsics& K) {
    if (cloud.empty()) throw InvalidArgument("default_virtual_camera: the cloud is empty");
    validate_point_cloud(cloud, "default_virtual_camera: cloud");
    std::size_t inside = 0;
    for (const auto& p : cloud.points) {
        if (p.z() <= 1e-6) continue;
        const double u = K.fx * p.x() / p.z() + K.cx, v = K.fy * p.y() / p.z() + K.cy;
        inside += u >= -0.5 && u < K.width - 0.5 && v >= -0.5 && v < K.height - 0.5;
    }
    if (2 * inside > cloud.size()) return Eigen::Matrix4d::Identity();

    // Look along the axis of least spread, so the view shows the cloud's largest extent.
    const Eigen::Map<const Eigen::Matrix3Xd> P = cloud.as_matrix();
    const Eigen::Vector3d centroid = P.rowwise().mean();
    const Eigen::Matrix3Xd C = P.colwise() - centroid;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(C * C.transpose());
    const Eigen::Vector3d forward = eig.eigenvectors().col(0);  // smallest eigenvalue
    Eigen::Vector3d down = eig.eigenvectors().col(1);
    const Eigen::Vector3d right = down.cross(forward);
    double extent = 0.0;  // the radius the field of view must hold
    for (Eigen::Index i = 0; i < C.cols(); ++i) {
        extent = std::max(extent, std::hypot(C.col(i).dot(right), C.col(i).dot(down)));
    }
    const double half_fov = std::atan(0.5 * std::min(K.width / K.fx, K.height / K.fy));
    const double distance = std::max(1e-3, 1.1 * extent / std::tan(half_fov));
    const Eigen::Vector3d centre = centroid - distance * forward;

    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();  // world -> camera
    Eigen::Matrix3d R;
    R.row(0) = right.transpose();
    R.row(1) = down.transpose();
    R.row(2) = forward.transpose();
    T.block<3, 3>(0, 0) = R;
    T.block<3, 1>(0, 3) = -R * centre;
    return T;
}

}  // namespace gmf::geometry
