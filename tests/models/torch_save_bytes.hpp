// SPDX-License-Identifier: MIT
// Files laid out as Python's torch.save writes them (pickle protocol 2 in a zip archive), built
// opcode by opcode, so that checkpoint handling is tested without Python: the reference project's
// model_best.pkl is `torch.save(model.state_dict())`, an OrderedDict.
#pragma once

#include <caffe2/serialize/inline_container.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace gmf::test {

class TorchSavePickle {
   public:
    TorchSavePickle() : bytes_("\x80\x02") {}

    TorchSavePickle& raw(const std::string& opcodes) {
        bytes_ += opcodes;
        return *this;
    }
    TorchSavePickle& str(const std::string& s) {  // BINUNICODE + BINPUT
        bytes_ += 'X';
        for (int i = 0; i < 4; ++i) bytes_ += static_cast<char>((s.size() >> (8 * i)) & 0xff);
        bytes_ += s;
        return put();
    }
    TorchSavePickle& global(const std::string& module, const std::string& name) {
        bytes_ += "c" + module + "\n" + name + "\n";
        return put();
    }
    TorchSavePickle& small_int(int v) {  // BININT1
        bytes_ += 'K';
        bytes_ += static_cast<char>(v);
        return *this;
    }
    // collections.OrderedDict() then MARK: entries follow, end_items() closes.
    TorchSavePickle& ordered_dict() {
        global("collections", "OrderedDict").raw(")R");
        return put().raw("(");
    }
    TorchSavePickle& dict() { return raw("}").put().raw("("); }
    TorchSavePickle& end_items() { return raw("u"); }
    // A float32 tensor of `numel` values stored in record data/<key>, with its hooks OrderedDict.
    TorchSavePickle& tensor(const std::string& storage_key, int numel) {
        return tensor_view(storage_key, numel, 0, numel);
    }
    // A 1-d view of `size` values from `offset` into a storage that declares `storage_numel`.
    TorchSavePickle& tensor_view(const std::string& storage_key, int storage_numel, int offset,
                                 int size) {
        global("torch._utils", "_rebuild_tensor_v2").raw("((");
        str("storage").global("torch", "FloatStorage").str(storage_key).str("cpu");
        small_int(storage_numel).raw("tQ");
        small_int(offset).small_int(size).raw("\x85").small_int(1).raw("\x85\x89");
        global("collections", "OrderedDict").raw(")RtR");
        return put();
    }
    std::string done() const { return bytes_ + "."; }

   private:
    TorchSavePickle& put() {  // BINPUT, as Python's pickler memoizes
        bytes_ += 'q';
        bytes_ += static_cast<char>(memo_++ & 0xff);
        return *this;
    }
    std::string bytes_;
    int memo_ = 0;
};

// Writes the zip archive torch.save would: <stem>/data.pkl and one record per storage.
inline void write_torch_save(
    const std::filesystem::path& path, const std::string& pickle,
    const std::vector<std::pair<std::string, std::vector<float>>>& storages) {
    caffe2::serialize::PyTorchStreamWriter writer(path.string());
    writer.writeRecord("data.pkl", pickle.data(), pickle.size());
    for (const auto& [key, values] : storages) {
        writer.writeRecord("data/" + key, values.data(), values.size() * sizeof(float));
    }
    writer.writeEndOfFile();
}

}  // namespace gmf::test
