// SPDX-License-Identifier: MIT
// Umbrella header of gmf/experiments: the paper's studies of `gmf experiment`, their options and
// typed results, and the reports written from them. The studies run on LibTorch (gmf::torch);
// report.hpp alone needs only gmf::core. Every public header of the area
// (tests/umbrella_check.cmake keeps it complete).
#pragma once

#include "gmf/experiments/experiment_options.hpp"
#include "gmf/experiments/experiment_sets.hpp"
#include "gmf/experiments/gmf_timing.hpp"
#include "gmf/experiments/model_variants.hpp"
#include "gmf/experiments/report.hpp"
#include "gmf/experiments/rows.hpp"
#include "gmf/experiments/studies.hpp"
#include "gmf/experiments/timing.hpp"
