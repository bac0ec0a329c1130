// SPDX-License-Identifier: MIT
// Umbrella header of gmf/training: training, validation and checkpoints (LibTorch,
// target gmf::torch).
// Every public header of the area (tests/umbrella_check.cmake keeps it complete).
#pragma once

#include "gmf/training/augment.hpp"
#include "gmf/training/batch.hpp"
#include "gmf/training/checkpoint.hpp"
#include "gmf/training/data_parallel.hpp"
#include "gmf/training/encoder_init.hpp"
#include "gmf/training/hard_negatives.hpp"
#include "gmf/training/image_cache.hpp"
#include "gmf/training/image_token_cache.hpp"
#include "gmf/training/init_weights.hpp"
#include "gmf/training/loss_weights.hpp"
#include "gmf/training/losses.hpp"
#include "gmf/training/pair_cache.hpp"
#include "gmf/training/run_log.hpp"
#include "gmf/training/synth_stream.hpp"
#include "gmf/training/trainer.hpp"
#include "gmf/training/validation.hpp"
