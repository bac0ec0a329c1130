// SPDX-License-Identifier: MIT
// Umbrella header of gmf/correspondence: descriptors -> putative correspondences, sampling,
// ground-truth labels.
// Every public header of the area (tests/umbrella_check.cmake keeps it complete).
#pragma once

#include "gmf/correspondence/labels.hpp"
#include "gmf/correspondence/matching.hpp"
#include "gmf/correspondence/sampling.hpp"
