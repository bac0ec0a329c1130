// SPDX-License-Identifier: MIT
// The data area: datasets as distributed (3DMatch layout, descriptor caches, RGB-D sequences,
// KITTI odometry), image perturbations, and the synthetic generator (data/synth.hpp).
#pragma once

#include "gmf/data/datasets/descriptor_cache.hpp"
#include "gmf/data/datasets/fragment_dataset.hpp"
#include "gmf/data/datasets/kitti_layout.hpp"
#include "gmf/data/datasets/kitti_odometry.hpp"
#include "gmf/data/datasets/rgbd_fragments.hpp"
#include "gmf/data/image_perturbation.hpp"
#include "gmf/data/synth.hpp"
