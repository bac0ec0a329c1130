// SPDX-License-Identifier: MIT
#include "gmf/evaluation/correspondence_render.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "gmf/core/error.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/core/transform.hpp"

namespace gmf::evaluation {

namespace {

std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

// Pixel centres sit at integer coordinates (geometry/camera.hpp), so a pixel is floor(u + 0.5).
int pixel(double u) { return int(std::floor(u + 0.5)); }

void put(ColorImage& img, int x, int y, const Rgb& c) {
    if (x < 0 || y < 0 || x >= img.width || y >= img.height) return;
    std::uint8_t* p = img.at(x, y);
    p[0] = c[0];
    p[1] = c[1];
    p[2] = c[2];
}

void brush(ColorImage& img, int x, int y, int width, const Rgb& c) {
    const int a = (width - 1) / 2, b = width / 2;
    for (int dy = -a; dy <= b; ++dy)
        for (int dx = -a; dx <= b; ++dx) put(img, x + dx, y + dy, c);
}

// Bresenham, so that a line between two pixels covers exactly max(|dx|, |dy|) + 1 of them.
void draw_line(ColorImage& img, const Eigen::Vector2d& a, const Eigen::Vector2d& b, int width,
               const Rgb& c) {
    int x0 = pixel(a.x()), y0 = pixel(a.y());
    const int x1 = pixel(b.x()), y1 = pixel(b.y());
    const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0);
    const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
    int err = dx + dy;
    for (;;) {
        brush(img, x0, y0, width, c);
        if (x0 == x1 && y0 == y1) break;
        const int e2 = 2 * err;
        if (e2 >= dy) {
            err += dy;
            x0 += sx;
        }
        if (e2 <= dx) {
            err += dx;
            y0 += sy;
        }
    }
}

void draw_disc(ColorImage& img, const Eigen::Vector2d& centre, int r, const Rgb& c) {
    const int cx = pixel(centre.x()), cy = pixel(centre.y());
    for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx)
            if (dx * dx + dy * dy <= r * r) put(img, cx + dx, cy + dy, c);
}

void check_inputs(const Correspondences& c, const std::vector<std::uint8_t>& inliers,
                  const LineStyle& style, const char* what) {
    validate_correspondences(c, what);
    if (inliers.size() != c.size()) {
        throw InvalidArgument(std::string(what) + ": " + std::to_string(inliers.size()) +
                              " inlier flags for " + std::to_string(c.size()) + " correspondences");
    }
    if (!style.line_colors.empty() && style.line_colors.size() != c.size()) {
        throw InvalidArgument(std::string(what) + ": " + std::to_string(style.line_colors.size()) +
                              " line colours for " + std::to_string(c.size()) + " correspondences");
    }
}

// A seeded partial Fisher-Yates: the first k of `v` become a random subset, the same on every
// platform.
void sample_front(std::vector<DrawnLine>& v, std::size_t k, Rng& rng) {
    for (std::size_t n = 0; n < k && n < v.size(); ++n) {
        const std::size_t j = n + std::size_t(rng.index(v.size() - n));
        std::swap(v[n], v[j]);
    }
}

// Keeps at most max_lines of the candidates (balanced between the classes when asked), then
// orders outliers before inliers: inliers are drawn on top.
std::vector<DrawnLine> choose(std::vector<DrawnLine> cand, const LineStyle& s,
                              CorrespondenceRender& out) {
    if (s.max_lines > 0 && cand.size() > s.max_lines) {
        Rng rng(s.seed);
        if (s.balance_classes) {
            std::vector<DrawnLine> in, outl;
            for (const auto& l : cand) (l.inlier ? in : outl).push_back(l);
            // Half each; a class short of its half lends the rest to the other.
            const std::size_t half = s.max_lines / 2;
            const std::size_t spare = outl.size() < s.max_lines - half ? s.max_lines - half - outl.size() : 0;
            const std::size_t n_in = std::min(in.size(), half + spare);
            const std::size_t n_out = std::min(outl.size(), s.max_lines - n_in);
            sample_front(in, n_in, rng);
            sample_front(outl, n_out, rng);
            in.resize(n_in);
            in.insert(in.end(), outl.begin(), outl.begin() + std::ptrdiff_t(n_out));
            out.not_sampled = cand.size() - in.size();
            cand = std::move(in);
        } else {
            sample_front(cand, s.max_lines, rng);
            out.not_sampled = cand.size() - s.max_lines;
            cand.resize(s.max_lines);
        }
    }
    std::stable_sort(cand.begin(), cand.end(), [](const DrawnLine& a, const DrawnLine& b) {
        return a.inlier != b.inlier ? !a.inlier : a.index < b.index;
    });
    return cand;
}

void draw_lines(ColorImage& img, const std::vector<DrawnLine>& lines, const LineStyle& s,
                CorrespondenceRender& out) {
    for (const auto& l : lines) {
        const Rgb& c = !s.line_colors.empty() ? s.line_colors[l.index]
                       : l.inlier              ? s.inlier_color
                                               : s.outlier_color;
        draw_line(img, l.from, l.to, s.line_width, c);
        if (s.endpoint_radius > 0) {
            draw_disc(img, l.from, s.endpoint_radius, c);
            draw_disc(img, l.to, s.endpoint_radius, c);
        }
        ++(l.inlier ? out.inliers_drawn : out.outliers_drawn);
    }
    out.lines = lines;
}

bool shown(bool inlier, const LineStyle& s) { return inlier ? s.draw_inliers : s.draw_outliers; }

void check_photo(const ColorImage& img, const CameraView& v, const char* side) {
    if (img.empty() || img.data.size() != std::size_t(img.width) * std::size_t(img.height) * 3) {
        throw InvalidArgument(std::string("render_correspondences_2d: ") + side + " image " +
                              size_text(img.width, img.height) + " is empty or has " +
                              std::to_string(img.data.size()) + " bytes");
    }
    if (v.K.width != img.width || v.K.height != img.height) {
        throw InvalidArgument(std::string("render_correspondences_2d: ") + side +
                              " intrinsics are for " + size_text(v.K.width, v.K.height) +
                              ", the image is " + size_text(img.width, img.height));
    }
    if (!(std::isfinite(v.K.fx) && std::isfinite(v.K.fy) && v.K.fx > 0 && v.K.fy > 0 &&
          std::isfinite(v.K.cx) && std::isfinite(v.K.cy) && v.T_cam_cloud.allFinite())) {
        throw InvalidArgument(std::string("render_correspondences_2d: ") + side +
                              " view needs finite fx, fy > 0, cx, cy and a finite T_cam_cloud");
    }
}

void check_range(double v, double lo, double hi, const char* name) {
    if (!(v >= lo && v <= hi)) {
        throw InvalidArgument(std::string(name) + " = " + std::to_string(v) + ": must be in [" +
                              std::to_string(lo) + ", " + std::to_string(hi) + "]");
    }
}

// 0 = ok, 1 = behind the camera, 2 = outside the photo.
int project_photo(const CameraView& v, const Eigen::Vector3d& p, Eigen::Vector2d* uv) {
    const Eigen::Vector3d c = apply(v.T_cam_cloud, p);
    if (!(c.z() > 0)) return 1;
    const double u = v.K.fx * c.x() / c.z() + v.K.cx, w = v.K.fy * c.y() / c.z() + v.K.cy;
    if (!(u >= -0.5 && u < v.K.width - 0.5 && w >= -0.5 && w < v.K.height - 0.5)) return 2;
    *uv = {u, w};
    return 0;
}

}  // namespace

Rgb weight_color(double w) {
    // viridis sampled at 0, 1/8, ..., 1 (matplotlib's table, CC0), linearly interpolated: nine
    // stops keep it within a couple of levels of the 256-entry table.
    static constexpr std::array<std::array<double, 3>, 9> stops = {{{68, 1, 84},
                                                                     {71, 44, 122},
                                                                     {59, 81, 139},
                                                                     {44, 113, 142},
                                                                     {33, 144, 141},
                                                                     {39, 173, 129},
                                                                     {92, 200, 99},
                                                                     {170, 220, 50},
                                                                     {253, 231, 37}}};
    if (std::isnan(w)) return {128, 128, 128};
    const double x = std::clamp(w, 0.0, 1.0) * 8.0;
    const std::size_t k = std::min<std::size_t>(std::size_t(x), 7);
    const double f = x - double(k);
    Rgb c{};
    for (int ch = 0; ch < 3; ++ch) {
        c[ch] = std::uint8_t(std::lround(stops[k][ch] + f * (stops[k + 1][ch] - stops[k][ch])));
    }
    return c;
}

void LineStyle::validate() const {
    check_range(line_width, 1, 9, "LineStyle.line_width");
    check_range(endpoint_radius, 0, 20, "LineStyle.endpoint_radius");
}

void Render2DOptions::validate() const {
    lines.validate();
    check_range(gap, 0, 1000, "Render2DOptions.gap");
    check_range(dim, 0, 1, "Render2DOptions.dim");
}

void Render3DOptions::validate() const {
    lines.validate();
    check_range(width, 16, 8192, "Render3DOptions.width");
    check_range(height, 16, 8192, "Render3DOptions.height");
    if (perspective && !(fov_deg > 1 && fov_deg < 170)) {
        throw InvalidArgument("Render3DOptions.fov_deg = " + std::to_string(fov_deg) +
                              ": must be in (1, 170)");
    }
    if (!view_direction.allFinite() || view_direction.norm() < 1e-9 || !up.allFinite() ||
        up.norm() < 1e-9) {
        throw InvalidArgument("Render3DOptions.view_direction and up must be finite and non-zero");
    }
    check_range(separation, 0, 100, "Render3DOptions.separation");
    if (!(margin >= 0 && margin < 0.4)) {
        throw InvalidArgument("Render3DOptions.margin = " + std::to_string(margin) +
                              ": must be in [0, 0.4)");
    }
    if (max_points < 1) throw InvalidArgument("Render3DOptions.max_points must be >= 1");
    check_range(point_radius, 0, 10, "Render3DOptions.point_radius");
}

bool VirtualCamera::project(const Eigen::Vector3d& p, Eigen::Vector2d* uv, double* depth) const {
    const Eigen::Vector3d c = apply(T_cam_world, p);
    double u, v;
    if (perspective) {
        if (!(c.z() > 0)) return false;
        u = focal * c.x() / c.z() + cx;
        v = focal * c.y() / c.z() + cy;
    } else {
        u = focal * c.x() + cx;
        v = focal * c.y() + cy;
    }
    if (!(u >= -0.5 && u < width - 0.5 && v >= -0.5 && v < height - 0.5)) return false;
    *uv = {u, v};
    if (depth) *depth = c.z();
    return true;
}

CorrespondenceRender render_correspondences_2d(const ColorImage& src_img, const CameraView& sv,
                                               const ColorImage& tgt_img, const CameraView& tv,
                                               const Correspondences& c,
                                               const std::vector<std::uint8_t>& inliers,
                                               const Render2DOptions& o) {
    o.validate();
    check_photo(src_img, sv, "source");
    check_photo(tgt_img, tv, "target");
    check_inputs(c, inliers, o.lines, "render_correspondences_2d");
    CorrespondenceRender out;
    out.target_offset_x = src_img.width + o.gap;
    ColorImage& img = out.image;
    img.width = out.target_offset_x + tgt_img.width;
    img.height = std::max(src_img.height, tgt_img.height);
    img.data.resize(std::size_t(img.width) * std::size_t(img.height) * 3);
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) put(img, x, y, o.background);
    const auto paste = [&](const ColorImage& photo, int x0) {
        for (int y = 0; y < photo.height; ++y) {
            for (int x = 0; x < photo.width; ++x) {
                const std::uint8_t* p = photo.at(x, y);
                std::uint8_t* q = img.at(x0 + x, y);
                for (int k = 0; k < 3; ++k) q[k] = std::uint8_t(std::lround(p[k] * (1.0 - o.dim)));
            }
        }
    };
    paste(src_img, 0);
    paste(tgt_img, out.target_offset_x);

    std::vector<DrawnLine> cand;
    for (std::size_t k = 0; k < c.size(); ++k) {
        DrawnLine l;
        l.index = k;
        l.inlier = inliers[k] != 0;
        const int a = project_photo(sv, c.src[k], &l.from);
        const int b = project_photo(tv, c.tgt[k], &l.to);
        if (a == 1 || b == 1) {
            ++out.behind_camera;
        } else if (a == 2 || b == 2) {
            ++out.outside_image;
        } else if (!shown(l.inlier, o.lines)) {
            ++out.hidden_class;
        } else {
            l.to.x() += out.target_offset_x;
            cand.push_back(l);
        }
    }
    draw_lines(img, choose(std::move(cand), o.lines, out), o.lines, out);
    return out;
}

CorrespondenceRender render_correspondences_3d(const PointCloud& source, const PointCloud& target,
                                               const Eigen::Matrix4d& T_tgt_src,
                                               const Correspondences& c,
                                               const std::vector<std::uint8_t>& inliers,
                                               const Render3DOptions& o) {
    o.validate();
    check_inputs(c, inliers, o.lines, "render_correspondences_3d");
    if (!T_tgt_src.allFinite()) {
        throw InvalidArgument("render_correspondences_3d: T_tgt_src has a non-finite entry");
    }
    // The view's axes (camera convention: x right, y down, z forward).
    const Eigen::Vector3d z = o.view_direction.normalized();
    Eigen::Vector3d x = z.cross(o.up);
    if (x.norm() < 1e-6)
        x = z.cross(std::abs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY());
    x.normalize();
    const Eigen::Vector3d y = z.cross(x);
    Eigen::Matrix3d R;
    R.row(0) = x;
    R.row(1) = y;
    R.row(2) = z;

    const auto sample = [&](const PointCloud& cloud, const Eigen::Matrix4d& T) {
        std::vector<Eigen::Vector3d> pts;
        const std::size_t stride = (cloud.size() + o.max_points - 1) / o.max_points;
        for (std::size_t k = 0; k < cloud.size(); k += std::max<std::size_t>(1, stride)) {
            if (cloud.points[k].allFinite()) pts.push_back(apply(T, cloud.points[k]));
        }
        return pts;
    };
    std::vector<Eigen::Vector3d> src = sample(source, T_tgt_src);
    const std::vector<Eigen::Vector3d> tgt = sample(target, Eigen::Matrix4d::Identity());
    Eigen::Vector3d offset = Eigen::Vector3d::Zero();
    if (o.separation > 0) {
        double lo = INFINITY, hi = -INFINITY;
        const auto extend = [&](const std::vector<Eigen::Vector3d>& pts) {
            for (const auto& p : pts) {
                lo = std::min(lo, x.dot(p));
                hi = std::max(hi, x.dot(p));
            }
        };
        extend(src);
        extend(tgt);
        if (hi > lo) offset = x * (o.separation * (hi - lo));
        for (auto& p : src) p += offset;
    }

    CorrespondenceRender out;
    std::vector<DrawnLine> cand;
    std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> ends(c.size());
    for (std::size_t k = 0; k < c.size(); ++k) {
        DrawnLine l;
        l.index = k;
        l.inlier = inliers[k] != 0;
        ends[k] = {apply(T_tgt_src, c.src[k]) + offset, c.tgt[k]};
        if (!shown(l.inlier, o.lines)) {
            ++out.hidden_class;
        } else {
            cand.push_back(l);
        }
    }
    std::vector<DrawnLine> lines = choose(std::move(cand), o.lines, out);

    // Frame everything that will be drawn: bounding box centre, then the tightest distance.
    std::vector<Eigen::Vector3d> all;
    all.reserve(src.size() + tgt.size() + 2 * lines.size());
    all.insert(all.end(), src.begin(), src.end());
    all.insert(all.end(), tgt.begin(), tgt.end());
    for (const auto& l : lines) {
        all.push_back(ends[l.index].first);
        all.push_back(ends[l.index].second);
    }
    VirtualCamera& cam = out.camera;
    cam.perspective = o.perspective;
    cam.width = o.width;
    cam.height = o.height;
    cam.cx = (o.width - 1) / 2.0;
    cam.cy = (o.height - 1) / 2.0;
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    if (!all.empty()) {
        Eigen::Vector3d lo = all.front(), hi = all.front();
        for (const auto& p : all) {
            lo = lo.cwiseMin(p);
            hi = hi.cwiseMax(p);
        }
        centre = (lo + hi) / 2;
    }
    const double hw = (o.width / 2.0) * (1 - 2 * o.margin) - 1,
                 hh = (o.height / 2.0) * (1 - 2 * o.margin) - 1;
    double ex = 0, ey = 0, ez = 0;  // half extents in the view's axes
    for (const auto& p : all) {
        const Eigen::Vector3d q = R * (p - centre);
        ex = std::max(ex, std::abs(q.x()));
        ey = std::max(ey, std::abs(q.y()));
        ez = std::max(ez, std::abs(q.z()));
    }
    double D = 0;
    if (o.perspective) {
        cam.focal = (std::min(o.width, o.height) / 2.0) / std::tan(o.fov_deg * M_PI / 360.0);
        const double r = std::max({ex, ey, ez, 1e-3});
        D = ez + 0.05 * r;  // every point at least 5% of the scene in front of the camera
        for (const auto& p : all) {
            const Eigen::Vector3d q = R * (p - centre);
            D = std::max({D, cam.focal * std::abs(q.x()) / hw - q.z(),
                          cam.focal * std::abs(q.y()) / hh - q.z()});
        }
    } else {
        cam.focal = std::min(hw / std::max(ex, 1e-3), hh / std::max(ey, 1e-3));
    }
    cam.T_cam_world = make_transform(R, -R * centre + Eigen::Vector3d(0, 0, D));

    ColorImage& img = out.image;
    img.width = o.width;
    img.height = o.height;
    img.data.resize(std::size_t(o.width) * std::size_t(o.height) * 3);
    for (int v = 0; v < img.height; ++v)
        for (int u = 0; u < img.width; ++u) put(img, u, v, o.background);
    std::vector<float> zbuf(std::size_t(o.width) * std::size_t(o.height),
                            std::numeric_limits<float>::infinity());
    double dmin = INFINITY, dmax = -INFINITY;
    for (const auto& p : all) {
        const double d = (cam.T_cam_world.row(2).head<3>().dot(p) + cam.T_cam_world(2, 3));
        dmin = std::min(dmin, d);
        dmax = std::max(dmax, d);
    }
    const auto splat = [&](const std::vector<Eigen::Vector3d>& pts, const Rgb& base) {
        for (const auto& p : pts) {
            Eigen::Vector2d uv;
            double d;
            if (!cam.project(p, &uv, &d)) continue;
            // Far points darker (down to half), which is what gives the flat splats depth.
            const double shade = dmax > dmin ? 1.0 - 0.5 * (d - dmin) / (dmax - dmin) : 1.0;
            const Rgb col = {std::uint8_t(std::lround(base[0] * shade)),
                             std::uint8_t(std::lround(base[1] * shade)),
                             std::uint8_t(std::lround(base[2] * shade))};
            const int pu = pixel(uv.x()), pv = pixel(uv.y()), r = o.point_radius;
            for (int dv = -r; dv <= r; ++dv) {
                for (int du = -r; du <= r; ++du) {
                    const int u = pu + du, v = pv + dv;
                    if (u < 0 || v < 0 || u >= o.width || v >= o.height) continue;
                    float& zb = zbuf[std::size_t(v) * std::size_t(o.width) + std::size_t(u)];
                    if (float(d) < zb) {
                        zb = float(d);
                        put(img, u, v, col);
                    }
                }
            }
        }
    };
    splat(tgt, o.target_color);
    splat(src, o.source_color);

    std::vector<DrawnLine> visible;
    for (auto l : lines) {
        if (cam.project(ends[l.index].first, &l.from) && cam.project(ends[l.index].second, &l.to)) {
            visible.push_back(l);
        } else {
            ++out.outside_image;  // only possible through round-off at the frame's edge
        }
    }
    draw_lines(img, visible, o.lines, out);
    return out;
}

}  // namespace gmf::evaluation
