// SPDX-License-Identifier: MIT
#include "gmf/models/detail/checkpoint_outline.hpp"

#include <c10/util/Exception.h>
#include <caffe2/serialize/inline_container.h>

#include <cstdint>
#include <cstring>
#include <memory>
#include <set>
#include <string>
#include <unordered_map>
#include <utility>

#include "gmf/models/detail/bounded_read_adapter.hpp"

namespace gmf::models::detail {

namespace {

// Only what locating the weights needs: containers, their string keys, and what is a tensor.
struct PickleNode {
    enum class Kind { kOther, kString, kGlobal, kTuple, kList, kDict, kOrderedDict, kTensor };
    Kind kind = Kind::kOther;
    std::string text;                                // kString: the value; kGlobal: "module.name"
    std::vector<std::shared_ptr<PickleNode>> items;  // tuple/list
    std::vector<std::pair<std::shared_ptr<PickleNode>, std::shared_ptr<PickleNode>>>
        entries;  // dicts
};
using NodePtr = std::shared_ptr<PickleNode>;

NodePtr make_node(PickleNode::Kind kind, std::string text = {}) {
    auto n = std::make_shared<PickleNode>();
    n->kind = kind;
    n->text = std::move(text);
    return n;
}

// A pickle virtual machine that builds PickleNodes instead of objects. Any malformed or unknown
// input makes run() return nullptr: the caller then just gives a less specific message.
class OutlineMachine {
   public:
    OutlineMachine(std::string_view bytes, std::size_t offset) : b_(bytes), pos_(offset) {}

    NodePtr run() {
        while (pos_ < b_.size()) {
            const auto op = static_cast<unsigned char>(b_[pos_++]);
            if (!step(op)) return nullptr;
            if (op == '.') return stack_.size() == 1 ? stack_.back() : nullptr;
        }
        return nullptr;
    }
    std::size_t position() const { return pos_; }

   private:
    bool have(std::size_t n) const { return b_.size() - pos_ >= n; }
    uint64_t read_le(std::size_t n) {
        uint64_t v = 0;
        for (std::size_t i = 0; i < n; ++i) {
            v |= static_cast<uint64_t>(static_cast<unsigned char>(b_[pos_ + i])) << (8 * i);
        }
        pos_ += n;
        return v;
    }
    bool skip(std::size_t n) {
        if (!have(n)) return false;
        pos_ += n;
        return true;
    }
    bool read_line(std::string* out) {
        const auto nl = b_.find('\n', pos_);
        if (nl == std::string_view::npos) return false;
        *out = std::string(b_.substr(pos_, nl - pos_));
        pos_ = nl + 1;
        return true;
    }
    // A length-prefixed string or bytes value; `text` keeps strings (bytes become kOther).
    bool push_counted(std::size_t len_bytes, bool text) {
        if (!have(len_bytes)) return false;
        const uint64_t n = read_le(len_bytes);
        if (!have(n)) return false;
        push(text ? make_node(PickleNode::Kind::kString, std::string(b_.substr(pos_, n)))
                  : make_node(PickleNode::Kind::kOther));
        pos_ += n;
        return true;
    }
    void push(NodePtr n) { stack_.push_back(std::move(n)); }
    bool pop(NodePtr* out) {
        if (stack_.empty() || (!marks_.empty() && stack_.size() <= marks_.back())) return false;
        *out = stack_.back();
        stack_.pop_back();
        return true;
    }
    // The items above the last MARK, which is removed.
    bool pop_mark(std::vector<NodePtr>* out) {
        if (marks_.empty()) return false;
        const std::size_t at = marks_.back();
        marks_.pop_back();
        out->assign(stack_.begin() + static_cast<std::ptrdiff_t>(at), stack_.end());
        stack_.resize(at);
        return true;
    }
    static bool add_pairs(const NodePtr& dict, const std::vector<NodePtr>& flat) {
        if (flat.size() % 2 != 0) return false;
        for (std::size_t i = 0; i < flat.size(); i += 2)
            dict->entries.emplace_back(flat[i], flat[i + 1]);
        return true;
    }
    bool memo_put(uint64_t key) {
        if (stack_.empty()) return false;
        memo_[key] = stack_.back();
        return true;
    }
    bool memo_get(uint64_t key) {
        const auto it = memo_.find(key);
        if (it == memo_.end()) return false;
        push(it->second);
        return true;
    }
    NodePtr reduce(const NodePtr& callable) const {
        if (callable->kind == PickleNode::Kind::kGlobal) {
            if (callable->text == "collections.OrderedDict") {
                return make_node(PickleNode::Kind::kOrderedDict);
            }
            // _rebuild_tensor_v2, _rebuild_parameter, _rebuild_qtensor, ...: a tensor, whose
            // arguments (storage, hooks OrderedDict) are not part of the checkpoint's layout.
            if (callable->text.rfind("torch._utils._rebuild_", 0) == 0) {
                return make_node(PickleNode::Kind::kTensor);
            }
        }
        return make_node(PickleNode::Kind::kOther);
    }

    bool step(unsigned char op) {
        using K = PickleNode::Kind;
        NodePtr a, b;
        std::vector<NodePtr> items;
        std::string module, name;
        switch (op) {
            case 0x80:
                return skip(1);  // PROTO
            case 0x95:
                return skip(8);  // FRAME
            case '.':
                return true;  // STOP
            case '(':
                marks_.push_back(stack_.size());
                return true;
            case 'c':  // GLOBAL
                if (!read_line(&module) || !read_line(&name)) return false;
                push(make_node(K::kGlobal, module + "." + name));
                return true;
            case 0x93:  // STACK_GLOBAL
                if (!pop(&b) || !pop(&a)) return false;
                push(make_node(K::kGlobal, a->text + "." + b->text));
                return true;
            case '}':
                push(make_node(K::kDict));
                return true;
            case ']':
                push(make_node(K::kList));
                return true;
            case ')':
                push(make_node(K::kTuple));
                return true;
            case 'X':
                return push_counted(4, true);  // BINUNICODE
            case 0x8c:
                return push_counted(1, true);  // SHORT_BINUNICODE
            case 0x8d:
                return push_counted(8, true);  // BINUNICODE8
            case 'T':
                return push_counted(4, true);  // BINSTRING
            case 'U':
                return push_counted(1, true);  // SHORT_BINSTRING
            case 'B':
                return push_counted(4, false);  // BINBYTES
            case 'C':
                return push_counted(1, false);  // SHORT_BINBYTES
            case 0x8e:
                return push_counted(8, false);  // BINBYTES8
            case 0x96:
                return push_counted(8, false);  // BYTEARRAY8
            case 'q':
                return have(1) && memo_put(read_le(1));  // BINPUT
            case 'r':
                return have(4) && memo_put(read_le(4));  // LONG_BINPUT
            case 0x94:
                return memo_put(memo_.size());  // MEMOIZE
            case 'h':
                return have(1) && memo_get(read_le(1));  // BINGET
            case 'j':
                return have(4) && memo_get(read_le(4));  // LONG_BINGET
            case 'J':
                if (!skip(4)) return false;
                push(make_node(K::kOther));
                return true;
            case 'K':
                if (!skip(1)) return false;
                push(make_node(K::kOther));
                return true;
            case 'M':
                if (!skip(2)) return false;
                push(make_node(K::kOther));
                return true;
            case 'G':
                if (!skip(8)) return false;
                push(make_node(K::kOther));
                return true;
            case 0x8a:
                if (!have(1) || !skip(read_le(1))) return false;
                push(make_node(K::kOther));
                return true;
            case 0x8b:
                if (!have(4) || !skip(read_le(4))) return false;
                push(make_node(K::kOther));
                return true;
            case 'N':
            case 0x88:
            case 0x89:
                push(make_node(K::kOther));
                return true;
            case 't':
            case 'l':  // TUPLE, LIST
                if (!pop_mark(&items)) return false;
                push(make_node(op == 't' ? K::kTuple : K::kList));
                stack_.back()->items = std::move(items);
                return true;
            case 0x85:
            case 0x86:
            case 0x87: {  // TUPLE1..3
                const int n = op - 0x84;
                auto t = make_node(K::kTuple);
                t->items.resize(static_cast<std::size_t>(n));
                for (int i = n - 1; i >= 0; --i) {
                    if (!pop(&t->items[static_cast<std::size_t>(i)])) return false;
                }
                push(t);
                return true;
            }
            case 'd':  // DICT
                if (!pop_mark(&items)) return false;
                push(make_node(K::kDict));
                return add_pairs(stack_.back(), items);
            case 'a':  // APPEND
                if (!pop(&a) || stack_.empty()) return false;
                stack_.back()->items.push_back(a);
                return true;
            case 'e':  // APPENDS
                if (!pop_mark(&items) || stack_.empty()) return false;
                for (auto& i : items) stack_.back()->items.push_back(i);
                return true;
            case 's':  // SETITEM
                if (!pop(&b) || !pop(&a) || stack_.empty()) return false;
                stack_.back()->entries.emplace_back(a, b);
                return true;
            case 'u':  // SETITEMS
                if (!pop_mark(&items) || stack_.empty()) return false;
                return add_pairs(stack_.back(), items);
            case 'R':
            case 0x81:  // REDUCE, NEWOBJ
                if (!pop(&b) || !pop(&a)) return false;
                push(reduce(a));
                return true;
            case 'b':
                return pop(&a) && !stack_.empty();  // BUILD: the state is not layout
            case 'Q':
                if (!pop(&a)) return false;
                push(make_node(K::kOther));
                return true;  // BINPERSID
            case 'P':
                if (!read_line(&name)) return false;
                push(make_node(K::kOther));
                return true;
            default:
                return false;
        }
    }

    std::string_view b_;
    std::size_t pos_;
    std::vector<NodePtr> stack_;
    std::vector<std::size_t> marks_;
    std::unordered_map<uint64_t, NodePtr> memo_;
};

bool holds_tensors(const PickleNode& dict) {
    for (const auto& e : dict.entries) {
        if (e.second->kind == PickleNode::Kind::kTensor) return true;
    }
    return false;
}

struct Candidate {
    WeightsLocation where;
    bool tensors = false;
};

void collect(const NodePtr& node, std::vector<std::string>& keys, std::set<const PickleNode*>& seen,
             std::vector<Candidate>& out) {
    using K = PickleNode::Kind;
    if ((node->kind != K::kDict && node->kind != K::kOrderedDict) ||
        !seen.insert(node.get()).second) {
        return;
    }
    out.push_back({{keys, node->kind == K::kOrderedDict}, holds_tensors(*node)});
    for (const auto& [key, value] : node->entries) {
        if (key->kind != K::kString) continue;  // only str keys can be written as ['key']
        keys.push_back(key->text);
        collect(value, keys, seen, out);
        keys.pop_back();
    }
}

// A single-quoted Python string literal.
std::string python_literal(const std::string& s) {
    std::string out = "'";
    for (const char c : s) {
        if (c == '\\' || c == '\'') out += '\\';
        out += c;
    }
    return out + "'";
}

// `s` escaped for use inside a double-quoted shell word.
std::string shell_double_quoted(const std::string& s) {
    std::string out = "\"";
    for (const char c : s) {
        if (c == '\\' || c == '"' || c == '$' || c == '`') out += '\\';
        out += c;
    }
    return out + "\"";
}

constexpr char kLegacyMagic[] = "\x80\x02\x8a\x0a\x6c\xfc\x9c\x46\xf9\x20\x6a\xa8\x50\x19";

}  // namespace

std::optional<WeightsLocation> locate_weights_in_pickle(std::string_view bytes, std::size_t offset,
                                                        std::size_t* end) {
    OutlineMachine machine(bytes, offset);
    const NodePtr root = machine.run();
    if (end) *end = machine.position();
    if (!root) return std::nullopt;
    std::vector<Candidate> all;
    std::vector<std::string> keys;
    std::set<const PickleNode*> seen;
    collect(root, keys, seen, all);
    const Candidate* best = nullptr;
    const auto rank = [](const Candidate& c) {
        return (c.where.ordered_dict && c.tensors) ? 3
               : c.where.ordered_dict              ? 2
               : c.tensors                         ? 1
                                                   : 0;
    };
    for (const Candidate& c : all) {
        if (rank(c) > 0 && (!best || rank(c) > rank(*best))) best = &c;
    }
    if (!best) return std::nullopt;
    return best->where;
}

bool pickle_is_well_formed(std::string_view pickle) {
    OutlineMachine machine(pickle, 0);
    return machine.run() != nullptr;
}

std::string pickle_length_error(std::string_view b) {
    std::size_t pos = 0;
    const auto le = [&](std::size_t n) {
        uint64_t v = 0;
        for (std::size_t i = 0; i < n; ++i) {
            v |= static_cast<uint64_t>(static_cast<unsigned char>(b[pos + i])) << (8 * i);
        }
        return v;
    };
    // Skips `n` bytes; false (stop: LibTorch fails there too) when fewer are left.
    const auto skip = [&](uint64_t n) {
        if (n > b.size() - pos) return false;
        pos += static_cast<std::size_t>(n);
        return true;
    };
    const auto skip_line = [&] {
        const auto nl = b.find('\n', pos);
        if (nl == std::string_view::npos) return false;
        pos = nl + 1;
        return true;
    };
    while (pos < b.size()) {
        const auto op = static_cast<unsigned char>(b[pos++]);
        std::size_t len_bytes = 0;
        switch (op) {
            case 'X': case 'T': case 'B': len_bytes = 4; break;       // BIN{UNICODE,STRING,BYTES}
            case 0x8c: case 'U': case 'C': len_bytes = 1; break;      // SHORT_* forms
            case 0x8d: case 0x8e: case 0x96: len_bytes = 8; break;    // BINUNICODE8, BINBYTES8, ...
            case 0x8a: len_bytes = 1; break;                          // LONG1
            case 0x8b: len_bytes = 4; break;                          // LONG4
            case 0x80: case 'K': case 'q': case 'h': if (!skip(1)) return ""; continue;
            case 'M': if (!skip(2)) return ""; continue;
            case 'J': case 'r': case 'j': if (!skip(4)) return ""; continue;
            case 'G': case 0x95: if (!skip(8)) return ""; continue;
            case 'c': if (!skip_line() || !skip_line()) return ""; continue;
            case 'P': case 'I': case 'L': case 'F': case 'S': case 'V': case 'g': case 'p':
                if (!skip_line()) return "";
                continue;
            case '.': return "";
            case '(': case ')': case ']': case '}': case 't': case 'l': case 'd': case 'a':
            case 'e': case 's': case 'u': case 'R': case 0x81: case 'b': case 'Q': case 'N':
            case 0x88: case 0x89: case 0x85: case 0x86: case 0x87: case 0x93: case 0x94:
            case '0': case '1': case '2':
                continue;
            default:
                return "";  // unknown to this walk: LibTorch's unpickler stops here too
        }
        if (len_bytes > b.size() - pos) return "";
        const uint64_t n = le(len_bytes);
        pos += len_bytes;
        if (n > b.size() - pos) {
            return "a value at byte " + std::to_string(pos - len_bytes - 1) + " declares " +
                   std::to_string(n) + " bytes, and " + std::to_string(b.size() - pos) +
                   " follow it";
        }
        pos += static_cast<std::size_t>(n);
    }
    return "";
}

bool is_legacy_torch_save(std::string_view file_bytes) {
    const std::size_t n = sizeof(kLegacyMagic) - 1;
    return file_bytes.size() >= n && std::memcmp(file_bytes.data(), kLegacyMagic, n) == 0;
}

std::optional<WeightsLocation> locate_weights(std::string_view file_bytes) {
    if (is_legacy_torch_save(file_bytes)) {
        // magic number, protocol version, sys info, then the object.
        std::size_t offset = 0;
        for (int i = 0; i < 3; ++i) {
            OutlineMachine skip(file_bytes, offset);
            if (!skip.run()) return std::nullopt;
            offset = skip.position();
        }
        return locate_weights_in_pickle(file_bytes, offset);
    }
    try {
        caffe2::serialize::PyTorchStreamReader reader(
            std::make_shared<BoundedReadAdapter>(file_bytes));
        if (!reader.hasRecord("data.pkl")) return std::nullopt;
        auto [data, size] = reader.getRecord("data.pkl");
        return locate_weights_in_pickle(
            std::string_view(static_cast<const char*>(data.get()), size));
    } catch (const c10::Error&) {
        return std::nullopt;  // not a zip archive: the caller reports the unpickler's error
    }
}

std::string keys_string(const std::vector<std::string>& keys) {
    std::string out;
    for (const std::string& key : keys) out += "['" + key + "']";
    return out;
}

std::string conversion_command(const std::string& path, const std::string& out,
                               const WeightsLocation& where) {
    std::string expr = "torch.load(" + python_literal(path) + ", map_location='cpu')";
    for (const std::string& key : where.keys) expr += "[" + python_literal(key) + "]";
    if (where.ordered_dict) expr = "dict(" + expr + ")";
    return "/usr/bin/python3 -c " + shell_double_quoted("import torch; torch.save(" + expr + ", " +
                                                        python_literal(out) + ")");
}

}  // namespace gmf::models::detail
