// SPDX-License-Identifier: MIT
// Umbrella header of gmf/core: the types every area shares: clouds, images, correspondences,
// transforms, errors, RNG, progress, shards.
// Every public header of the area (tests/umbrella_check.cmake keeps it complete).
#pragma once

#include "gmf/core/correspondences.hpp"
#include "gmf/core/error.hpp"
#include "gmf/core/image.hpp"
#include "gmf/core/memory.hpp"
#include "gmf/core/pair_views.hpp"
#include "gmf/core/point_cloud.hpp"
#include "gmf/core/progress.hpp"
#include "gmf/core/rng.hpp"
#include "gmf/core/shard.hpp"
#include "gmf/core/transform.hpp"
