// SPDX-License-Identifier: MIT
#pragma once

#include "gmf/evaluation/correspondence_render.hpp"
#include "gmf/evaluation/curves.hpp"
#include "gmf/evaluation/html_report.hpp"
#include "gmf/evaluation/metrics.hpp"
#include "gmf/evaluation/plots.hpp"
#include "gmf/evaluation/protocol.hpp"
#include "gmf/evaluation/report.hpp"
