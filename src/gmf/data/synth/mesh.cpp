// SPDX-License-Identifier: MIT
#include "gmf/data/synth/mesh.hpp"

namespace gmf::data::synth {

void Mesh::add_quad(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                    const Eigen::Vector3d& p3, int material) {
    Surface s;
    s.material = material;
    s.origin = p0;
    s.u_axis = (p1 - p0).normalized();
    s.normal = (p1 - p0).cross(p3 - p0).normalized();
    s.v_axis = s.normal.cross(s.u_axis);
    const int sid = static_cast<int>(surfaces.size());
    surfaces.push_back(s);
    const int base = static_cast<int>(vertices.size());
    vertices.insert(vertices.end(), {p0, p1, p2, p3});
    triangles.emplace_back(base, base + 1, base + 2);
    triangles.emplace_back(base, base + 2, base + 3);
    triangle_surface.insert(triangle_surface.end(), {sid, sid});
}

void Mesh::add_box(const Eigen::Isometry3d& pose, const Eigen::Vector3d& half, int material) {
    auto corner = [&](int sx, int sy, int sz) {
        return Eigen::Vector3d(pose * Eigen::Vector3d(sx * half.x(), sy * half.y(), sz * half.z()));
    };
    // Faces listed counter-clockwise seen from outside, so each normal points outwards.
    add_quad(corner(-1, -1, -1), corner(-1, 1, -1), corner(1, 1, -1), corner(1, -1, -1), material);
    add_quad(corner(-1, -1, 1), corner(1, -1, 1), corner(1, 1, 1), corner(-1, 1, 1), material);
    add_quad(corner(-1, -1, -1), corner(1, -1, -1), corner(1, -1, 1), corner(-1, -1, 1), material);
    add_quad(corner(1, 1, -1), corner(-1, 1, -1), corner(-1, 1, 1), corner(1, 1, 1), material);
    add_quad(corner(-1, 1, -1), corner(-1, -1, -1), corner(-1, -1, 1), corner(-1, 1, 1), material);
    add_quad(corner(1, -1, -1), corner(1, 1, -1), corner(1, 1, 1), corner(1, -1, 1), material);
}

void Mesh::append(const Mesh& other) {
    const int vbase = static_cast<int>(vertices.size());
    const int sbase = static_cast<int>(surfaces.size());
    vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
    surfaces.insert(surfaces.end(), other.surfaces.begin(), other.surfaces.end());
    for (std::size_t t = 0; t < other.triangles.size(); ++t) {
        triangles.push_back(other.triangles[t] + Eigen::Vector3i::Constant(vbase));
        triangle_surface.push_back(other.triangle_surface[t] + sbase);
    }
}

}  // namespace gmf::data::synth
