// SPDX-License-Identifier: MIT
#include "gmf/data/synth/raster.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace gmf::data::synth {

namespace {

constexpr double kEdgeEps = 1e-9;  // barycentric units

struct ScreenVertex {
    double u, v, inv_z;
};

// Sutherland-Hodgman against the plane z = near: a triangle becomes 0, 3 or 4 vertices.
int clip_near(const Eigen::Vector3d in[3], double near, Eigen::Vector3d out[4]) {
    int n = 0;
    for (int i = 0; i < 3; ++i) {
        const Eigen::Vector3d& a = in[i];
        const Eigen::Vector3d& b = in[(i + 1) % 3];
        const bool ina = a.z() >= near, inb = b.z() >= near;
        if (ina) out[n++] = a;
        if (ina != inb) {
            const double t = (near - a.z()) / (b.z() - a.z());
            out[n++] = a + t * (b - a);
        }
    }
    return n;
}

void raster_triangle(const ScreenVertex& a, const ScreenVertex& b, const ScreenVertex& c, int sid,
                     RenderBuffers& out) {
    const double area = (b.u - a.u) * (c.v - a.v) - (b.v - a.v) * (c.u - a.u);
    if (std::abs(area) < 1e-12) return;
    const int x0 = std::max(0, int(std::ceil(std::min({a.u, b.u, c.u}))));
    const int x1 = std::min(out.width - 1, int(std::floor(std::max({a.u, b.u, c.u}))));
    const int y0 = std::max(0, int(std::ceil(std::min({a.v, b.v, c.v}))));
    const int y1 = std::min(out.height - 1, int(std::floor(std::max({a.v, b.v, c.v}))));
    if (x0 > x1 || y0 > y1) return;
    const double inv_area = 1.0 / area;
    // Edge functions are affine in (x, y): evaluate their gradients once.
    auto edge = [](const ScreenVertex& p, const ScreenVertex& q, double x, double y) {
        return (q.u - p.u) * (y - p.v) - (q.v - p.v) * (x - p.u);
    };
    const double dw0 = -(c.v - b.v), dw1 = -(a.v - c.v), dw2 = -(b.v - a.v);
    for (int y = y0; y <= y1; ++y) {
        double w0 = edge(b, c, x0, y), w1 = edge(c, a, x0, y), w2 = edge(a, b, x0, y);
        for (int x = x0; x <= x1; ++x, w0 += dw0, w1 += dw1, w2 += dw2) {
            const double b0 = w0 * inv_area, b1 = w1 * inv_area, b2 = w2 * inv_area;
            // A pixel centre on an edge two triangles share must not fall through both: the
            // incremental edge functions carry rounding, so accept a hair outside.
            if (b0 < -kEdgeEps || b1 < -kEdgeEps || b2 < -kEdgeEps) continue;
            // 1/z is affine in screen space, z is not: interpolate 1/z (perspective-correct).
            const double inv_z = b0 * a.inv_z + b1 * b.inv_z + b2 * c.inv_z;
            if (!(inv_z > 0)) continue;
            const float z = float(1.0 / inv_z);
            const std::size_t i = out.index(x, y);
            if (out.depth[i] == 0.0f || z < out.depth[i]) {
                out.depth[i] = z;
                out.surface[i] = sid;
            }
        }
    }
}

}  // namespace

RenderBuffers rasterize(const Mesh& mesh, const PinholeIntrinsics& k,
                        const Eigen::Matrix4d& T_world_cam, double near) {
    RenderBuffers out;
    out.width = k.width;
    out.height = k.height;
    out.depth.assign(std::size_t(k.width) * k.height, 0.0f);
    out.surface.assign(out.depth.size(), -1);
    const Eigen::Matrix3d Rt = T_world_cam.topLeftCorner<3, 3>().transpose();
    const Eigen::Vector3d t = T_world_cam.topRightCorner<3, 1>();
    std::vector<Eigen::Vector3d> cam(mesh.vertices.size());
    for (std::size_t i = 0; i < cam.size(); ++i) cam[i] = Rt * (mesh.vertices[i] - t);

    auto project = [&](const Eigen::Vector3d& p) {
        return ScreenVertex{k.fx * p.x() / p.z() + k.cx, k.fy * p.y() / p.z() + k.cy, 1.0 / p.z()};
    };
    for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
        const Eigen::Vector3i& tri = mesh.triangles[f];
        const Eigen::Vector3d v[3] = {cam[tri[0]], cam[tri[1]], cam[tri[2]]};
        if (v[0].z() < near && v[1].z() < near && v[2].z() < near) continue;
        Eigen::Vector3d poly[4];
        const int n = clip_near(v, near, poly);
        if (n < 3) continue;
        ScreenVertex s[4];
        for (int i = 0; i < n; ++i) s[i] = project(poly[i]);
        for (int i = 1; i + 1 < n; ++i)
            raster_triangle(s[0], s[i], s[i + 1], mesh.triangle_surface[f], out);
    }
    return out;
}

}  // namespace gmf::data::synth
