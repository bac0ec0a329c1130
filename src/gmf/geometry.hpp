// SPDX-License-Identifier: MIT
// Umbrella header of gmf/geometry: search, downsampling, normals, descriptors, Procrustes, cameras.
#pragma once

#include "gmf/geometry/camera.hpp"
#include "gmf/geometry/fpfh.hpp"
#include "gmf/geometry/kdtree.hpp"
#include "gmf/geometry/normals.hpp"
#include "gmf/geometry/point_render.hpp"
#include "gmf/geometry/procrustes.hpp"
#include "gmf/geometry/voxel.hpp"
