// SPDX-License-Identifier: MIT
// Umbrella header of gmf/evaluation: the benchmark protocol, its metrics, reports and plots.
// Every public header of the area (tests/umbrella_check.cmake keeps it complete).
#pragma once

#include "gmf/evaluation/correspondence_render.hpp"
#include "gmf/evaluation/curves.hpp"
#include "gmf/evaluation/html_report.hpp"
#include "gmf/evaluation/merge.hpp"
#include "gmf/evaluation/metrics.hpp"
#include "gmf/evaluation/plots.hpp"
#include "gmf/evaluation/point_viewer.hpp"
#include "gmf/evaluation/protocol.hpp"
#include "gmf/evaluation/report.hpp"
