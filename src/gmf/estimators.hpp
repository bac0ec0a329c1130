// SPDX-License-Identifier: MIT
// Umbrella header of gmf/estimators: correspondences (or clouds) -> T_tgt_src: RANSAC, SC²-PCR,
// FGR, ICP, SVD.
// Every public header of the area (tests/umbrella_check.cmake keeps it complete).
#pragma once

#include "gmf/estimators/fgr.hpp"
#include "gmf/estimators/icp.hpp"
#include "gmf/estimators/ransac.hpp"
#include "gmf/estimators/registration_result.hpp"
#include "gmf/estimators/safeguard.hpp"
#include "gmf/estimators/sc2pcr.hpp"
#include "gmf/estimators/svd.hpp"
#include "gmf/estimators/weighted_sampler.hpp"
