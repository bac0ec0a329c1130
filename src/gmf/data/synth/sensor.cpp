// SPDX-License-Identifier: MIT
#include "gmf/data/synth/sensor.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "gmf/core/error.hpp"

namespace gmf::data::synth {

namespace {

// Kinect v1 geometry for the disparity quantisation: the sensor measures disparity at its native
// 640 px resolution whatever size we render at.
constexpr double kFocalBaseline = 585.0 * 0.075;  // px * m

double axial_sigma(double z) { return 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4); }

}  // namespace

void SensorOptions::validate() const {
    auto fail = [](const std::string& field, double v, const char* rule) {
        throw InvalidArgument("SensorOptions." + field + " = " + std::to_string(v) + ": " + rule);
    };
    if (!(min_depth > 0.0)) fail("min_depth", min_depth, "must be > 0");
    if (!(max_depth > min_depth && max_depth <= 20.0))
        fail("max_depth", max_depth, "must be in (min_depth, 20] m");
    if (!(noise_scale >= 0.0 && noise_scale <= 10.0))
        fail("noise_scale", noise_scale, "must be in [0, 10]");
    if (!(disparity_step >= 0.0 && disparity_step <= 1.0))
        fail("disparity_step", disparity_step, "must be in [0, 1] px");
    if (!(grazing_cos >= 0.0 && grazing_cos < 1.0))
        fail("grazing_cos", grazing_cos, "must be in [0, 1)");
    if (!(edge_dropout >= 0.0 && edge_dropout <= 1.0))
        fail("edge_dropout", edge_dropout, "must be in [0, 1]");
    if (!(hole_rate >= 0.0 && hole_rate <= 50.0))
        fail("hole_rate", hole_rate, "must be in [0, 50]");
    if (!(pixel_dropout >= 0.0 && pixel_dropout < 1.0))
        fail("pixel_dropout", pixel_dropout, "must be in [0, 1)");
    if (!(colour_noise >= 0.0 && colour_noise <= 0.5))
        fail("colour_noise", colour_noise, "must be in [0, 0.5]");
    if (!(ambient >= 0.0 && ambient <= 1.0)) fail("ambient", ambient, "must be in [0, 1]");
}

ColorImage shade_colour(const Scene& scene, const RenderBuffers& buffers,
                        const PinholeIntrinsics& k, const Eigen::Matrix4d& T_world_cam,
                        const SensorOptions& options, double exposure, Rng& rng) {
    return shade_colour(scene, buffers, k, T_world_cam, options,
                        scene_lighting(scene, options.ambient), exposure, rng);
}

ColorImage shade_colour(const Scene& scene, const RenderBuffers& buffers,
                        const PinholeIntrinsics& k, const Eigen::Matrix4d& T_world_cam,
                        const SensorOptions& options, const Lighting& lighting, double exposure,
                        Rng& rng) {
    // Multiplying by 1.0 is exact, so the default light (white, intensity and exposure 1) gives
    // the very bytes this function gave before lighting could change.
    const double direct = (1.0 - lighting.ambient) * 1.6 * lighting.intensity;
    const double gain = lighting.exposure * exposure;
    ColorImage image;
    image.width = buffers.width;
    image.height = buffers.height;
    image.data.assign(std::size_t(image.width) * image.height * 3, 0);
    const Eigen::Matrix3d R = T_world_cam.topLeftCorner<3, 3>();
    const Eigen::Vector3d t = T_world_cam.topRightCorner<3, 1>();
    for (int y = 0; y < buffers.height; ++y) {
        for (int x = 0; x < buffers.width; ++x) {
            const std::size_t i = buffers.index(x, y);
            Eigen::Vector3f colour = Eigen::Vector3f::Zero();
            if (buffers.surface[i] >= 0) {
                const Surface& s = scene.mesh.surfaces[buffers.surface[i]];
                const Eigen::Vector3d p = R * back_project(k, x, y, buffers.depth[i]) + t;
                const Eigen::Vector3d d = p - s.origin;
                colour = albedo(scene.materials[s.material], d.dot(s.u_axis), d.dot(s.v_axis));
                const Eigen::Vector3d l = lighting.position - p;
                const double dist2 = l.squaredNorm();
                const double lambert = std::abs(s.normal.dot(l)) / std::sqrt(dist2);
                const double shade = lighting.ambient + direct * lambert / (1.0 + 0.15 * dist2);
                colour = colour.cwiseProduct(lighting.colour) * float(shade * gain);
            }
            std::uint8_t* px = image.at(x, y);
            for (int c = 0; c < 3; ++c) {
                const double v = colour[c] + options.colour_noise * rng.normal();
                px[c] = std::uint8_t(std::clamp(std::lround(v * 255.0), 0L, 255L));
            }
        }
    }
    return image;
}

DepthImage ideal_depth(const RenderBuffers& buffers) {
    DepthImage d;
    d.width = buffers.width;
    d.height = buffers.height;
    d.data = buffers.depth;
    return d;
}

DepthImage simulate_depth(const Scene& scene, const RenderBuffers& buffers,
                          const PinholeIntrinsics& k, const Eigen::Matrix4d& T_world_cam,
                          const SensorOptions& options, Rng& rng) {
    const int W = buffers.width, H = buffers.height;
    DepthImage out;
    out.width = W;
    out.height = H;
    out.data.assign(std::size_t(W) * H, 0.0f);
    const Eigen::Matrix3d Rt = T_world_cam.topLeftCorner<3, 3>().transpose();
    std::vector<std::uint8_t> keep(out.data.size(), 0);
    for (int y = 0; y < H; ++y) {
        for (int x = 0; x < W; ++x) {
            const std::size_t i = buffers.index(x, y);
            const double z = buffers.depth[i];
            if (buffers.surface[i] < 0 || z < options.min_depth || z > options.max_depth) continue;
            // Grazing returns scatter away from the sensor: their loss grows as the angle does.
            const Eigen::Vector3d n = Rt * scene.mesh.surfaces[buffers.surface[i]].normal;
            const double c = std::abs(n.dot(back_project(k, x, y, 1.0).normalized()));
            if (c < options.grazing_cos && rng.uniform() * options.grazing_cos > c) continue;
            if (rng.uniform() < options.pixel_dropout) continue;
            keep[i] = 1;
        }
    }
    // Depth edges: the projector's shadow and mixed pixels lose returns on both sides of a jump.
    auto jump = [&](std::size_t a, std::size_t b) {
        const float za = buffers.depth[a], zb = buffers.depth[b];
        return std::abs(za - zb) > 0.03f + 0.02f * std::max(za, zb);
    };
    std::vector<std::uint8_t> edge(out.data.size(), 0);
    for (int y = 0; y < H; ++y) {
        for (int x = 0; x < W; ++x) {
            const std::size_t i = buffers.index(x, y);
            if ((x + 1 < W && jump(i, i + 1)) || (y + 1 < H && jump(i, i + W))) {
                edge[i] = 1;
                if (x + 1 < W) edge[i + 1] = 1;
                if (y + 1 < H) edge[i + W] = 1;
            }
        }
    }
    for (std::size_t i = 0; i < edge.size(); ++i) {
        if (edge[i] && rng.uniform() < options.edge_dropout) keep[i] = 0;
    }
    // Random holes: dark, specular or absorbing patches the sensor does not see.
    const int holes = int(options.hole_rate * 2.0 * rng.uniform() + 0.5);
    for (int h = 0; h < holes; ++h) {
        const double cx = rng.uniform(0, W), cy = rng.uniform(0, H);
        const double rx = rng.uniform(2.0, 0.08 * W), ry = rng.uniform(2.0, 0.08 * W);
        for (int y = std::max(0, int(cy - ry)); y < std::min(H, int(cy + ry) + 1); ++y) {
            for (int x = std::max(0, int(cx - rx)); x < std::min(W, int(cx + rx) + 1); ++x) {
                const double dx = (x - cx) / rx, dy = (y - cy) / ry;
                if (dx * dx + dy * dy <= 1.0) keep[buffers.index(x, y)] = 0;
            }
        }
    }
    for (std::size_t i = 0; i < keep.size(); ++i) {
        if (!keep[i]) continue;
        double z =
            buffers.depth[i] + options.noise_scale * axial_sigma(buffers.depth[i]) * rng.normal();
        if (options.disparity_step > 0.0) {
            const double d =
                std::round(kFocalBaseline / z / options.disparity_step) * options.disparity_step;
            z = kFocalBaseline / d;
        }
        z = std::round(z * 1000.0) / 1000.0;
        if (z >= options.min_depth && z <= options.max_depth) out.data[i] = float(z);
    }
    return out;
}

}  // namespace gmf::data::synth
