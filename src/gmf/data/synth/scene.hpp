// SPDX-License-Identifier: MIT
// Procedural indoor scenes in the spirit of 3DMatch's rooms: a room shell (rectangular or L-shaped,
// floor, walls, ceiling, baseboards, doors, posters), furniture along the walls and in the free
// space (cabinets, shelves, desks, tables, chairs, sofas, box stacks, pillars), and rows of up to
// repeated_max identical pieces painted differently along an otherwise bare wall, plus identical
// chairs around tables: the case where structure-only matching finds consistent wrong
// correspondences (GMF paper Fig. 1). World frame: z up, the floor at z = 0, metres.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "gmf/core/rng.hpp"
#include "gmf/data/synth/mesh.hpp"
#include "gmf/data/synth/texture.hpp"

namespace gmf::data::synth {

struct SceneOptions {
    double clutter = 0.8;     // scales how densely furniture fills the walls and the free space
    int repeated_groups_min = 2;  // rows of identical furniture per scene, drawn in
    int repeated_groups = 3;      // [repeated_groups_min, repeated_groups]
    int repeated_min = 3;     // instances per row, drawn in [repeated_min, repeated_max]
    int repeated_max = 6;
    double free_radius = 0.9;  // metres: kept free around the camera path (a camera right in front
                               // of a pillar sees one plane, which no real fragment is)

    void validate() const;
};

// One copy of a repeated piece: points inside its oriented box belong to it.
struct RepeatedInstance {
    int group = 0;  // copies of a group share geometry exactly
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();  // box centre frame -> world
    Eigen::Vector3d half = Eigen::Vector3d::Zero();          // half extents, metres

    bool contains(const Eigen::Vector3d& p_world, double margin) const;
};

struct Scene {
    Mesh mesh;
    std::vector<Material> materials;
    std::vector<RepeatedInstance> repeated;
    std::vector<Eigen::Vector2d> outline;  // room polygon on the floor, counter-clockwise
    Eigen::Vector2d centre = Eigen::Vector2d::Zero();  // centre of the camera's free disc
    double camera_radius = 0.5;  // metres: the camera path stays within this of `centre`
    double ceiling = 2.7;        // metres
    Eigen::Vector3d light = Eigen::Vector3d::Zero();  // a point light under the ceiling
};

// A random scene; every draw comes from `rng`, so a forked Rng per scene makes scenes independent.
// With `photos`, some surfaces wear photographs (apply_photo, from a stream of their own): the
// geometry and every other surface's paint are those of the same seed without photos.
Scene generate_scene(const SceneOptions& options, Rng& rng, const PhotoLibrary* photos = nullptr);

}  // namespace gmf::data::synth
