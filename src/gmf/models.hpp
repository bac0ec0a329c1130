// SPDX-License-Identifier: MIT
// Umbrella header of gmf/models (LibTorch, target gmf_torch): the backbone interface and registry,
// the backbones, their building blocks and state_dict loading.
#pragma once

#include "gmf/models/backbone.hpp"
#include "gmf/models/backbones/pointdsc.hpp"
#include "gmf/models/backbones/pointdsc_solver.hpp"
#include "gmf/models/nn/geometry.hpp"
#include "gmf/models/nn/nonlocal_block.hpp"
#include "gmf/models/state_dict.hpp"
