// SPDX-License-Identifier: MIT
// A flag that takes one of an enum's names (models::VariantNames tables, backbone_config.hpp).
#pragma once

#include <CLI/CLI.hpp>
#include <string>
#include <utility>
#include <vector>

namespace gmf::app {

// An option that takes one of `names` and stores the value it names in `target`. The help lists
// the names and the default (CLI11's enum transformer would show and accept their integers).
template <class Enum>
CLI::Option* add_named_option(CLI::App* cmd, const std::string& flag, Enum& target,
                              const std::vector<std::pair<std::string, Enum>>& names,
                              const std::string& help) {
    std::vector<std::string> accepted;
    std::string default_name;
    for (const auto& [name, value] : names) {
        accepted.push_back(name);
        if (value == target) default_name = name;
    }
    return cmd
        ->add_option_function<std::string>(
            flag,
            [&target, names](const std::string& given) {
                for (const auto& [name, value] : names) {
                    if (name == given) target = value;
                }
            },
            help)
        ->check(CLI::IsMember(accepted))
        ->default_str(default_name);
}

}  // namespace gmf::app
