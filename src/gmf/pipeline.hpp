// SPDX-License-Identifier: MIT
// Umbrella header of gmf/pipeline: clouds -> registration and dataset evaluation, the shipped
// models, the automatic method, a trained model as an estimator and its export, and `gmf prepare`'s
// dataset preparation (those three in gmf::torch).
// Every public header of the area (tests/umbrella_check.cmake keeps it complete).
#pragma once

#include "gmf/pipeline/evaluate_dataset.hpp"
#include "gmf/pipeline/free_space_verification.hpp"
#include "gmf/pipeline/keypoint_cache.hpp"
#include "gmf/pipeline/learned_estimator.hpp"
#include "gmf/pipeline/method_choice.hpp"
#include "gmf/pipeline/model_export.hpp"
#include "gmf/pipeline/prepare_dataset.hpp"
#include "gmf/pipeline/register_pair.hpp"
#include "gmf/pipeline/shipped_models.hpp"
