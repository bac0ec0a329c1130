// SPDX-License-Identifier: MIT
// method "auto", the default of `gmf register` and gmf.register (issue 16 item 7): the shipped
// method that scores best on the project's benchmarks for the inputs given, and why.
#pragma once

#include <string>

namespace gmf::pipeline {

struct AutoMethod {
    std::string method;
    std::string reason;  // for the result's JSON / Registration.method_choice
};

AutoMethod auto_method(bool with_images);

// One line for --help.
std::string auto_method_help();

}  // namespace gmf::pipeline
