// SPDX-License-Identifier: MIT
// Umbrella header of gmf/estimators: correspondences (or clouds) -> T_tgt_src.
#pragma once

#include "gmf/estimators/fgr.hpp"
#include "gmf/estimators/icp.hpp"
#include "gmf/estimators/ransac.hpp"
#include "gmf/estimators/registration_result.hpp"
#include "gmf/estimators/svd.hpp"
