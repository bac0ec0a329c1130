// SPDX-License-Identifier: MIT
// Umbrella header of gmf/experiments: what the studies of `gmf experiment` produce and the reports
// made from it. Every public header of the area (tests/umbrella_check.cmake keeps it complete).
#pragma once

#include "gmf/experiments/report.hpp"
