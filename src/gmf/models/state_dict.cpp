// SPDX-License-Identifier: MIT
#include "gmf/models/state_dict.hpp"

#include <map>
#include <sstream>

#include "gmf/core/error.hpp"
#include "gmf/io/atomic_file.hpp"

namespace gmf::models {

namespace {

std::string join_key(const std::string& prefix, const std::string& name) {
    return prefix.empty() ? name : prefix + "." + name;
}

std::string sizes_string(c10::IntArrayRef sizes) {
    std::ostringstream s;
    s << sizes;
    return s.str();
}

// c10::Error::what() carries a C++ backtrace after the first line; users need only the message.
std::string first_line(const c10::Error& e) {
    const std::string msg = e.what_without_backtrace();
    const auto end = msg.find('\n');
    return end == std::string::npos ? msg : msg.substr(0, end);
}

std::string conversion_hint(const std::filesystem::path& path) {
    std::filesystem::path plain = path;
    plain.replace_filename(path.stem().string() + "_plain.pt");
    return "/usr/bin/python3 -c \"import torch; torch.save(dict(torch.load('" + path.string() +
           "', map_location='cpu')), '" + plain.string() + "')\"";
}

}  // namespace

TensorDict state_dict(const torch::nn::Module& module) {
    TensorDict out;
    const auto add_own = [&out](const std::string& prefix, const torch::nn::Module& m) {
        for (const auto& p : m.named_parameters(/*recurse=*/false)) {
            out.emplace_back(join_key(prefix, p.key()), p.value());
        }
        for (const auto& b : m.named_buffers(/*recurse=*/false)) {
            out.emplace_back(join_key(prefix, b.key()), b.value());
        }
    };
    // The root separately: named_modules(include_self) needs a shared_ptr-owned module.
    add_own("", module);
    for (const auto& item : module.named_modules("", /*include_self=*/false)) {
        add_own(item.key(), *item.value());
    }
    return out;
}

TensorDict read_tensor_dict(const std::filesystem::path& path) {
    const std::string bytes = io::read_file(path);
    const std::vector<char> data(bytes.begin(), bytes.end());
    torch::IValue value;
    try {
        value = torch::pickle_load(data);
    } catch (const c10::Error& e) {
        const std::string msg = first_line(e);
        // LibTorch 1.13's unpickler builds an OrderedDict as None and then asserts on it.
        if (msg.find("GenericDict") != std::string::npos) {
            throw FormatError(path.string() +
                              ": holds an OrderedDict (what torch.save(model.state_dict()) "
                              "writes), which LibTorch 1.13 cannot unpickle; convert it once to "
                              "a plain dict with: " +
                              conversion_hint(path));
        }
        throw FormatError(path.string() + ": not a torch.save'd dict of tensors: " + msg);
    }
    if (!value.isGenericDict()) {
        throw FormatError(path.string() + ": expected a dict of tensors, got " +
                          value.tagKind());
    }
    TensorDict out;
    for (const auto& entry : value.toGenericDict()) {
        if (!entry.key().isString()) {
            throw FormatError(path.string() + ": a key is a " + entry.key().tagKind() +
                              ", expected str");
        }
        const std::string key = entry.key().toStringRef();
        if (!entry.value().isTensor()) {
            throw FormatError(path.string() + ": key '" + key + "' holds a " +
                              entry.value().tagKind() + ", expected a tensor");
        }
        out.emplace_back(key, entry.value().toTensor());
    }
    return out;
}

void write_tensor_dict(const std::filesystem::path& path, const TensorDict& dict) {
    c10::Dict<std::string, torch::Tensor> d;
    for (const auto& [key, tensor] : dict) d.insert(key, tensor.detach().cpu().contiguous());
    const std::vector<char> bytes = torch::pickle_save(torch::IValue(d));
    io::write_file_atomic(path, std::string_view(bytes.data(), bytes.size()));
}

void load_state_dict(torch::nn::Module& module, const TensorDict& dict,
                     const std::string& source) {
    std::map<std::string, const torch::Tensor*> given;
    for (const auto& [key, tensor] : dict) {
        if (!given.emplace(key, &tensor).second) {
            throw FormatError(source + ": key '" + key + "' appears twice");
        }
    }
    const TensorDict expected = state_dict(module);
    std::vector<std::string> missing;
    for (const auto& [key, target] : expected) {
        if (!given.count(key)) missing.push_back(key);
    }
    std::vector<std::string> unexpected;
    {
        std::map<std::string, bool> known;
        for (const auto& item : expected) known[item.first] = true;
        for (const auto& item : dict) {
            if (!known.count(item.first)) unexpected.push_back(item.first);
        }
    }
    if (!missing.empty() || !unexpected.empty()) {
        std::ostringstream msg;
        msg << source << ": does not match the model (" << expected.size() << " keys, file has "
            << dict.size() << ")";
        if (!missing.empty()) {
            msg << "; missing key '" << missing.front() << "'";
            if (missing.size() > 1) msg << " and " << missing.size() - 1 << " more";
        }
        if (!unexpected.empty()) {
            msg << "; unexpected key '" << unexpected.front() << "'";
            if (unexpected.size() > 1) msg << " and " << unexpected.size() - 1 << " more";
        }
        throw FormatError(msg.str());
    }
    for (const auto& [key, target] : expected) {
        const torch::Tensor& value = *given.at(key);
        if (value.sizes() != target.sizes()) {
            throw FormatError(source + ": key '" + key + "': shape " +
                              sizes_string(value.sizes()) + " in the file, " +
                              sizes_string(target.sizes()) + " in the model");
        }
        if (value.is_floating_point() != target.is_floating_point()) {
            throw FormatError(source + ": key '" + key + "': dtype " +
                              std::string(c10::toString(value.scalar_type())) +
                              " in the file, " +
                              std::string(c10::toString(target.scalar_type())) +
                              " in the model");
        }
    }
    torch::NoGradGuard no_grad;
    for (const auto& [key, target] : expected) {
        torch::Tensor t = target;  // shares storage with the module's tensor
        t.copy_(*given.at(key));
    }
}

void load_state_dict(torch::nn::Module& module, const std::filesystem::path& path) {
    load_state_dict(module, read_tensor_dict(path), path.string());
}

void save_state_dict(const torch::nn::Module& module, const std::filesystem::path& path) {
    write_tensor_dict(path, state_dict(module));
}

}  // namespace gmf::models
