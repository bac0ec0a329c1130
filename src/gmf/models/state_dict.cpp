// SPDX-License-Identifier: MIT
#include "gmf/models/state_dict.hpp"

#include <caffe2/serialize/inline_container.h>
#include <torch/csrc/jit/serialization/unpickler.h>

#include <algorithm>
#include <cstring>
#include <map>
#include <sstream>
#include <unordered_map>

#include "gmf/core/error.hpp"
#include "gmf/io/atomic_file.hpp"
#include "gmf/io/mapped_file.hpp"
#include "gmf/models/detail/bounded_read_adapter.hpp"
#include "gmf/models/detail/checkpoint_outline.hpp"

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

std::filesystem::path plain_name(const std::filesystem::path& path) {
    std::filesystem::path plain = path;
    plain.replace_filename(path.stem().string() + "_plain.pt");
    return plain;
}

// The file could not be read as a plain dict of tensors: say why, and when the weights can be
// found in it (an OrderedDict, a nested dict, the pre-1.6 format), the one line that fixes it.
[[noreturn]] void throw_unreadable(const std::filesystem::path& path, std::string_view bytes,
                                   const std::string& why) {
    const auto where = detail::locate_weights(bytes);
    const bool legacy = detail::is_legacy_torch_save(bytes);
    const bool nothing_to_convert =
        !where || (!where->ordered_dict && where->keys.empty() && !legacy);
    if (nothing_to_convert) {
        throw FormatError(path.string() + ": not a torch.save'd dict of tensors: " + why +
                          (legacy ? " (the pre-1.6 torch.save format, which LibTorch cannot "
                                    "read: re-save it with Python's torch.save)"
                                  : ""));
    }
    std::string what;
    if (where->ordered_dict) {
        what = "holds an OrderedDict";
        if (!where->keys.empty()) what += " under " + detail::keys_string(where->keys);
        what +=
            " (what torch.save(model.state_dict()) writes), which LibTorch 1.13 cannot "
            "unpickle (pytorch#37213)";
    } else if (!where->keys.empty()) {
        what = "keeps its tensors under " + detail::keys_string(where->keys);
    } else {
        what = "is a dict of tensors";
    }
    if (legacy) what += ", in the pre-1.6 torch.save format, which LibTorch cannot read";
    throw FormatError(path.string() + ": " + what +
                      "; convert it once to a plain dict of tensors with: " +
                      detail::conversion_command(path.string(), plain_name(path).string(), *where));
}


// The byte size of each storage record, by the address of the buffer the unpickler was given.
using StorageRecords = std::unordered_map<const void*, std::size_t>;

// torch::pickle_load, but with the size of every storage record kept. LibTorch 1.13's unpickler
// gives a storage the byte size data.pkl declares (numel × itemsize), not its record's size, so
// a record shorter than declared makes every later read of the tensor run past the buffer
// (issue 21: a heap out-of-bounds read from a crafted weights file). check_tensor_record compares
// the two once the file is unpickled, before any tensor data is touched.
torch::IValue unpickle_archive(std::string_view bytes, const std::filesystem::path& path,
                               StorageRecords* records) {
    caffe2::serialize::PyTorchStreamReader reader(
        std::make_shared<detail::BoundedReadAdapter>(bytes));
    // torch.save's layout (what pickle_load reads): the object in data.pkl, storages in data/KEY.
    auto record = reader.getRecord("data.pkl");
    const at::DataPtr pickle = std::move(std::get<0>(record));
    const std::size_t size = std::get<1>(record);
    const std::string too_long =
        detail::pickle_length_error({static_cast<const char*>(pickle.get()), size});
    if (!too_long.empty()) throw FormatError(path.string() + ": data.pkl: " + too_long);
    if (!detail::pickle_is_well_formed({static_cast<const char*>(pickle.get()), size})) {
        throw FormatError(path.string() + ": data.pkl is not a well-formed pickle of the kind "
                                          "torch.save writes (truncated, altered or hostile)");
    }
    std::size_t at = 0;
    const auto read_pickle = [&](char* buffer, std::size_t n) {
        const std::size_t k = std::min(n, size - at);
        std::memcpy(buffer, static_cast<const char*>(pickle.get()) + at, k);
        at += k;
        return k;
    };
    const auto read_record = [&reader, records](const std::string& name) {
        auto [data, size] = reader.getRecord("data/" + name);
        (*records)[data.get()] = size;
        return std::move(data);
    };
    torch::jit::Unpickler unpickler(read_pickle, /*type_resolver=*/nullptr,
                                    /*obj_loader=*/nullptr, read_record,
                                    /*device=*/c10::nullopt);
    unpickler.set_version(reader.version());
    return unpickler.parse_ivalue();
}

// The tensor's storage must be the record it names, no larger than that record, and its view
// (offset, sizes, strides) must lie inside the storage.
void check_tensor_record(const std::filesystem::path& path, const std::string& key,
                         const torch::Tensor& t, const StorageRecords& records) {
    const auto fail = [&](const std::string& why) {
        throw FormatError(path.string() + ": tensor '" + key + "': " + why +
                          " (a truncated or altered file)");
    };
    if (!t.has_storage() || t.layout() != torch::kStrided) fail("is not a dense tensor");
    const c10::Storage& storage = t.storage();
    std::size_t record = 0;
    if (storage.nbytes() > 0 || t.numel() > 0) {
        const auto it = records.find(storage.data());
        if (it == records.end()) fail("its storage is not a record of the archive");
        record = it->second;
    }
    if (storage.nbytes() > record) {
        fail("its header declares " + std::to_string(storage.nbytes()) +
             " bytes, its data record holds " + std::to_string(record));
    }
    if (t.numel() == 0) return;
    // The last element's index, without overflow: offset + Σ (size - 1) · stride.
    unsigned __int128 last = static_cast<unsigned __int128>(t.storage_offset());
    for (int64_t d = 0; d < t.dim(); ++d) {
        if (t.stride(d) < 0) fail("has a negative stride");
        last += static_cast<unsigned __int128>(t.size(d) - 1) *
                static_cast<unsigned __int128>(t.stride(d));
    }
    const unsigned __int128 end = (last + 1) * static_cast<unsigned __int128>(t.element_size());
    if (t.storage_offset() < 0 || end > record) {
        fail("its view reaches past the " + std::to_string(record) + " bytes of its data record");
    }
}

// Weights with NaN or Inf load silently and surface later as a backtrace far from the file.
void check_tensor_finite(const std::filesystem::path& path, const std::string& key,
                         const torch::Tensor& t) {
    if (!t.is_floating_point() && !t.is_complex()) return;
    if (!torch::isfinite(t).all().item<bool>()) {
        const int64_t bad = (~torch::isfinite(t)).sum().item<int64_t>();
        throw FormatError(path.string() + ": tensor '" + key + "': " + std::to_string(bad) +
                          " of its " + std::to_string(t.numel()) + " values are NaN or Inf");
    }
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
    const io::MappedFile file(path);
    return parse_tensor_dict(file.bytes(), path);
}

TensorDict parse_tensor_dict(std::string_view bytes, const std::filesystem::path& path) {
    StorageRecords records;
    torch::IValue value;
    try {
        value = unpickle_archive(bytes, path, &records);
    } catch (const Error&) {
        throw;  // our own checks name the file already
    } catch (const c10::Error& e) {
        // An OrderedDict with items: the unpickler builds it as None, then asserts on SETITEMS.
        throw_unreadable(path, bytes, first_line(e));
    } catch (const std::exception& e) {
        // The unpickler's type-tag parser throws torch::jit::ErrorReport, which is no c10::Error
        // (fuzz_checkpoint: "Unknown type constructor" escaped as an uncaught exception).
        const std::string what = e.what();
        const auto start = what.find_first_not_of(" \n");
        const std::string text = start == std::string::npos ? what : what.substr(start);
        throw_unreadable(path, bytes, text.substr(0, text.find('\n')));
    }
    if (!value.isGenericDict()) {
        // An empty OrderedDict comes back as None.
        throw_unreadable(path, bytes,
                         std::string("expected a dict of tensors, got ") + value.tagKind());
    }
    TensorDict out;
    for (const auto& entry : value.toGenericDict()) {
        if (!entry.key().isString()) {
            throw FormatError(path.string() + ": a key is a " + entry.key().tagKind() +
                              ", expected str");
        }
        const std::string key = entry.key().toStringRef();
        if (entry.value().isGenericDict()) {
            throw_unreadable(path, bytes, "key '" + key + "' holds a dict, expected a tensor");
        }
        if (!entry.value().isTensor()) {
            throw FormatError(path.string() + ": key '" + key + "' holds a " +
                              entry.value().tagKind() + ", expected a tensor");
        }
        out.emplace_back(key, entry.value().toTensor());
    }
    // Every tensor's bytes are checked to lie inside its record before anything reads them.
    for (const auto& [key, tensor] : out) check_tensor_record(path, key, tensor, records);
    for (const auto& [key, tensor] : out) check_tensor_finite(path, key, tensor);
    return out;
}

void write_tensor_dict(const std::filesystem::path& path, const TensorDict& dict) {
    c10::Dict<std::string, torch::Tensor> d;
    for (const auto& [key, tensor] : dict) d.insert(key, tensor.detach().cpu().contiguous());
    const std::vector<char> bytes = torch::pickle_save(torch::IValue(d));
    io::write_file_atomic(path, std::string_view(bytes.data(), bytes.size()));
}

void load_state_dict(torch::nn::Module& module, const TensorDict& dict, const std::string& source) {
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
            throw FormatError(source + ": key '" + key + "': shape " + sizes_string(value.sizes()) +
                              " in the file, " + sizes_string(target.sizes()) + " in the model");
        }
        if (value.is_floating_point() != target.is_floating_point()) {
            throw FormatError(source + ": key '" + key + "': dtype " +
                              std::string(c10::toString(value.scalar_type())) + " in the file, " +
                              std::string(c10::toString(target.scalar_type())) + " in the model");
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
