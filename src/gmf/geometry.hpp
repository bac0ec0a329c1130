// SPDX-License-Identifier: MIT
// Umbrella header of gmf/geometry: search, downsampling, normals, FPFH, Procrustes, cameras.
// Every public header of the area (tests/umbrella_check.cmake keeps it complete).
#pragma once

#include "gmf/geometry/camera.hpp"
#include "gmf/geometry/descriptor_scan.hpp"
#include "gmf/geometry/fpfh.hpp"
#include "gmf/geometry/fpfh_json.hpp"
#include "gmf/geometry/free_space.hpp"
#include "gmf/geometry/kdtree.hpp"
#include "gmf/geometry/normals.hpp"
#include "gmf/geometry/point_render.hpp"
#include "gmf/geometry/procrustes.hpp"
#include "gmf/geometry/voxel.hpp"
