// SPDX-License-Identifier: MIT
// Umbrella header of gmf/correspondence: descriptors -> putative correspondences, sampling, labels.
#pragma once

#include "gmf/correspondence/labels.hpp"
#include "gmf/correspondence/matching.hpp"
#include "gmf/correspondence/sampling.hpp"
