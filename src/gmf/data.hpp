// SPDX-License-Identifier: MIT
// Umbrella header of gmf/data: datasets as distributed (3DMatch layout, descriptor caches, RGB-D
// sequences, KITTI odometry), image perturbations and the synthetic generator.
// Every public header of the area (tests/umbrella_check.cmake keeps it complete).
#pragma once

#include "gmf/data/datasets/descriptor_cache.hpp"
#include "gmf/data/datasets/fragment_dataset.hpp"
#include "gmf/data/datasets/fragment_overlap.hpp"
#include "gmf/data/datasets/kitti_layout.hpp"
#include "gmf/data/datasets/kitti_odometry.hpp"
#include "gmf/data/datasets/prepared_manifest.hpp"
#include "gmf/data/datasets/rgbd_fragments.hpp"
#include "gmf/data/image_perturbation.hpp"
#include "gmf/data/synth.hpp"
#include "gmf/data/synth/fragment.hpp"
#include "gmf/data/synth/furniture.hpp"
#include "gmf/data/synth/fusion.hpp"
#include "gmf/data/synth/generator.hpp"
#include "gmf/data/synth/lighting.hpp"
#include "gmf/data/synth/mesh.hpp"
#include "gmf/data/synth/neighbour_grid.hpp"
#include "gmf/data/synth/overlap.hpp"
#include "gmf/data/synth/photo_library.hpp"
#include "gmf/data/synth/randomize.hpp"
#include "gmf/data/synth/raster.hpp"
#include "gmf/data/synth/scene.hpp"
#include "gmf/data/synth/sensor.hpp"
#include "gmf/data/synth/texture.hpp"
#include "gmf/data/synth/trajectory.hpp"
