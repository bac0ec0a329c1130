// SPDX-License-Identifier: MIT
// A triangle soup with one texture frame per planar surface: the renderer needs, for a pixel, which
// surface it sees and the surface's (u, v) in metres to evaluate the procedural texture there.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

namespace gmf::data::synth {

struct Surface {
    int material = 0;                                   // index into Scene::materials
    Eigen::Vector3d origin = Eigen::Vector3d::Zero();   // texture frame, world metres
    Eigen::Vector3d u_axis = Eigen::Vector3d::UnitX();  // unit, in the surface plane
    Eigen::Vector3d v_axis = Eigen::Vector3d::UnitY();  // unit, in the surface plane
    Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit (either side: shading is two-sided)
};

struct Mesh {
    std::vector<Eigen::Vector3d> vertices;  // world metres
    std::vector<Eigen::Vector3i> triangles;
    std::vector<int> triangle_surface;  // one per triangle, index into surfaces
    std::vector<Surface> surfaces;

    std::size_t triangle_count() const { return triangles.size(); }

    // A planar convex quad p0 p1 p2 p3 (in order around it) textured with `material`; its texture
    // frame starts at p0 with u along p0->p1.
    void add_quad(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                  const Eigen::Vector3d& p3, int material);

    // An oriented box: `pose` maps box coordinates (centred, |x_k| <= half_k) to world. Each of
    // the six faces is its own surface.
    void add_box(const Eigen::Isometry3d& pose, const Eigen::Vector3d& half, int material);

    // Appends `other` (its surfaces keep their materials).
    void append(const Mesh& other);
};

}  // namespace gmf::data::synth
