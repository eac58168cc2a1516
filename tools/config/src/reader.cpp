// The strict reader: a TOML file checked against its schema, every mistake named by file, line
// and key.
#include "config/reader.h"

#include <algorithm>
#include <filesystem>
#include <sstream>

#include <toml++/toml.h>

namespace hinf::config {
namespace {

namespace fs = std::filesystem;

const toml::table& root_of(const std::shared_ptr<const void>& p) { return *static_cast<const toml::table*>(p.get()); }
const toml::table* as_table(const void* p) { return static_cast<const toml::table*>(p); }
int line_of(const toml::source_region& s) { return static_cast<int>(s.begin.line); }
// A number node as a double (an integer beyond 2^53 rounds: toml++ refuses that conversion).
double as_double(const toml::node& n) {
  return n.is_integer() ? static_cast<double>(n.value<std::int64_t>().value()) : n.value<double>().value();
}

// Mistakes of one file, in line order, thrown as one ConfigError (line 0: the whole file).
class Errors {
 public:
  explicit Errors(std::string file) : file_(std::move(file)) {}
  void add(int line, std::string msg) { items_.emplace_back(line, std::move(msg)); }
  void throw_if_any() {
    if (items_.empty()) return;
    std::stable_sort(items_.begin(), items_.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    std::string all;
    for (const auto& [line, msg] : items_) {
      if (!all.empty()) all += "\n";
      all += file_ + (line > 0 ? ":" + std::to_string(line) : "") + ": " + msg;
    }
    throw ConfigError(all);
  }

 private:
  std::string file_;
  std::vector<std::pair<int, std::string>> items_;
};

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

// The closest name within two edits (a typo), else "".
std::string closest(const std::string& name, const std::vector<std::string>& names) {
  std::string best;
  std::size_t best_d = 3;
  for (const auto& n : names) {
    const std::size_t d = edit_distance(name, n);
    if (d < best_d && d < n.size()) best = n, best_d = d;
  }
  return best;
}

std::string join(const std::vector<std::string>& v, const std::string& sep, const std::string& quote = "") {
  std::string r;
  for (const auto& x : v) r += (r.empty() ? "" : sep) + quote + x + quote;
  return r;
}

std::string got(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a floating-point number";
    case toml::node_type::boolean: return "true/false";
    case toml::node_type::array: return "an array";
    case toml::node_type::table: return "a table";
    default: return "a date or time";
  }
}

std::string int_text(double v) { return std::to_string(static_cast<long long>(v)); }

// The mistake in a present value, or "" when it is good.
std::string value_error(const Key& k, const toml::node& n, const std::string& dir) {
  auto range_error = [&](double v) -> std::string {
    if (!std::isfinite(v)) return "must be finite (got " + fmt(v) + ")";
    if (!k.range.contains(v)) return "must be " + k.range.text(k.unit, k.type == Type::integer) + " (got " + fmt(v) + ")";
    return "";
  };
  switch (k.type) {
    case Type::number:
      if (!n.is_number()) return "expected a number (got " + got(n) + ")";
      return range_error(as_double(n));
    case Type::integer:
      if (!n.is_integer()) return "expected an integer (got " + got(n) + ")";
      return range_error(static_cast<double>(n.value<std::int64_t>().value()));
    case Type::boolean:
      return n.is_boolean() ? "" : "expected true or false (got " + got(n) + ")";
    case Type::text:
      return n.is_string() ? "" : "expected a string (got " + got(n) + ")";
    case Type::path: {
      if (!n.is_string()) return "expected a file path (got " + got(n) + ")";
      const fs::path p = fs::path(dir) / n.value<std::string>().value();
      return fs::exists(p) ? "" : "file not found: " + p.lexically_normal().string();
    }
    case Type::choice: {
      if (!n.is_string()) return "expected a string, " + k.expectation() + " (got " + got(n) + ")";
      const std::string v = n.value<std::string>().value();
      if (std::find(k.choices.begin(), k.choices.end(), v) != k.choices.end()) return "";
      for (const auto& [old, now] : k.old_spellings) {
        if (v == old) return "'" + old + "' is no longer accepted: write '" + now + "' (one spelling of each unit in every file)";
      }
      return "unknown value '" + v + "' (expected " + k.expectation() + ")";
    }
    case Type::texts: {
      if (n.is_string()) return "";
      const toml::array* a = n.as_array();
      if (!a || a->empty()) return "expected " + k.expectation() + " (got " + (a ? "an empty array" : got(n)) + ")";
      for (std::size_t i = 0; i < a->size(); ++i) {
        const toml::node& e = *a->get(i);
        if (!e.is_string()) return "element " + std::to_string(i + 1) + " of " + std::to_string(a->size()) + ": expected a string (got " + got(e) + ")";
      }
      return "";
    }
    case Type::numbers: {
      const toml::array* a = n.as_array();
      if (!a) return "expected " + k.expectation() + " (got " + got(n) + ")";
      for (std::size_t i = 0; i < a->size(); ++i) {
        const toml::node& e = *a->get(i);
        const std::string which = "element " + std::to_string(i + 1) + " of " + std::to_string(a->size());
        if (!e.is_number()) return which + ": expected a number (got " + got(e) + ")";
        const std::string r = range_error(as_double(e));
        if (!r.empty()) return which + " " + r;
      }
      return "";
    }
  }
  return "";
}

}  // namespace

// ---- schema ------------------------------------------------------------------------------

bool Range::contains(double v) const {
  return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
}

std::string Range::text(const std::string& unit, bool integer) const {
  const std::string u = unit.empty() ? "" : " " + unit;
  const bool lo_f = std::isfinite(lo), hi_f = std::isfinite(hi);
  auto num = [&](double v) { return integer ? int_text(v) : fmt(v); };
  if (integer && lo_f && hi_f) return num(lo) + ".." + num(hi) + u;
  std::string s;
  if (lo_f) s = (lo_open ? "> " : ">= ") + num(lo);
  if (hi_f) s += (s.empty() ? "" : " and ") + std::string(hi_open ? "< " : "<= ") + num(hi);
  return s.empty() ? "" : s + u;
}

Key Key::or_default(double v) const {
  Key k = *this;
  k.need = Need::optional;
  k.has_default = true;
  k.default_number = v;
  return k;
}
Key Key::or_text(const char* v) const {
  Key k = *this;
  k.need = Need::optional;
  k.has_default = true;
  k.default_text = v;
  return k;
}
Key Key::or_bool(bool v) const { return or_default(v ? 1.0 : 0.0); }
Key Key::optional(const std::string& meaning) const {
  Key k = *this;
  k.need = Need::optional;
  k.absent = meaning;
  return k;
}
Key Key::derived(const std::string& how) const {
  Key k = *this;
  k.need = Need::derived;
  k.absent = how;
  return k;
}

std::string Key::expectation() const {
  const std::string r = range.text(unit, type == Type::integer);
  const std::string in_unit = unit.empty() ? "" : " in " + unit;
  switch (type) {
    case Type::number: return "a number" + (r.empty() ? in_unit : " " + r);
    case Type::integer: return "an integer" + (r.empty() ? in_unit : " " + r);
    case Type::boolean: return "true or false";
    case Type::text: return "a string";
    case Type::path: return "a file path (relative to this file)";
    case Type::choice: return choices.size() == 2 ? "'" + choices[0] + "' or '" + choices[1] + "'" : "one of " + join(choices, ", ", "'");
    case Type::numbers: return "an array of numbers" + (r.empty() ? in_unit : " " + r);
    case Type::texts: return "a string or a non-empty array of strings";
  }
  return "";
}

std::string Key::default_shown() const {
  if (!has_default) return need == Need::required ? "required" : absent;
  switch (type) {
    case Type::boolean: return default_number != 0 ? "true" : "false";
    case Type::text:
    case Type::choice:
    case Type::texts:
    case Type::path: return "\"" + default_text + "\"";
    case Type::integer: return int_text(default_number);
    default: return fmt(default_number);
  }
}

namespace {
Key make(const std::string& name, Type t, const std::string& unit, Range r, const std::string& doc) {
  Key k;
  k.name = name;
  k.type = t;
  k.unit = unit;
  k.range = r;
  k.doc = doc;
  return k;
}
}  // namespace

Key number(const std::string& n, const std::string& u, Range r, const std::string& d) { return make(n, Type::number, u, r, d); }
Key integer(const std::string& n, const std::string& u, Range r, const std::string& d) { return make(n, Type::integer, u, r, d); }
Key boolean(const std::string& n, const std::string& d) { return make(n, Type::boolean, "", any(), d); }
Key text(const std::string& n, const std::string& d) { return make(n, Type::text, "", any(), d); }
Key path(const std::string& n, const std::string& d) { return make(n, Type::path, "", any(), d); }
Key numbers(const std::string& n, const std::string& u, Range r, const std::string& d) { return make(n, Type::numbers, u, r, d); }
Key texts(const std::string& n, const std::string& d) { return make(n, Type::texts, "", any(), d); }
Key choice(const std::string& n, std::vector<std::string> values, const std::string& d) {
  Key k = make(n, Type::choice, "", any(), d);
  k.choices = std::move(values);
  return k;
}

const Variant* Section::variant(const std::string& value) const {
  for (const Variant& v : variants) {
    if (v.value == value) return &v;
  }
  return nullptr;
}

const Section* Schema::section(const std::string& name) const {
  for (const Section& s : sections) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

// ---- document ----------------------------------------------------------------------------

Document::Document(const std::string& path, const Schema& schema) : path_(path), schema_(&schema) {
  if (!fs::is_regular_file(path)) throw ConfigError(path + ": " + schema.kind + " file not found");
  auto root = std::make_shared<toml::table>();
  try {
    *root = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    std::ostringstream o;
    o << path << ":" << e.source().begin.line << ": TOML syntax error (column " << e.source().begin.column
      << "): " << e.description();
    throw ConfigError(o.str());
  }
  root_ = root;
  std::vector<std::string> names;
  for (const Section& s : schema.sections) names.push_back(s.name);
  auto bracket = [](const Section& s) { return s.array ? "[[" + s.name + "]]" : "[" + s.name + "]"; };
  std::vector<std::string> shown;
  for (const Section& s : schema.sections) shown.push_back(bracket(s));
  Errors errs(path);
  for (auto&& [k, v] : *root) {
    const std::string name(k.str());
    const Section* s = schema.section(name);
    const int line = line_of(k.source());
    if (!s && !v.is_table() && !v.is_array_of_tables()) {
      errs.add(line, "key '" + name + "' is outside every section (sections: " + join(shown, ", ") + ")");
    } else if (!s) {
      const std::string near = closest(name, names);
      errs.add(line, "unknown section [" + name + "] " +
                         (near.empty() ? "(sections: " + join(shown, ", ") + ")" : "(did you mean " + bracket(*schema.section(near)) + "?)"));
    } else if (s->array && !v.is_array_of_tables()) {
      errs.add(line, "'" + name + "' must be an array of tables ([[" + name + "]])");
    } else if (!s->array && !v.is_table()) {
      errs.add(line, "'" + name + "' must be a table ([" + name + "])");
    }
  }
  for (const Section& s : schema.sections) {
    if (s.required && !root->contains(s.name)) errs.add(0, "missing section " + bracket(s) + " (" + s.doc + ")");
  }
  errs.throw_if_any();
}

bool Document::has(const std::string& section) const { return root_of(root_).contains(section); }

Table Document::table(const std::string& name, const std::string& variant) const {
  const Section* s = schema_->section(name);
  if (!s || s->array) throw std::logic_error("config: no table [" + name + "] in the " + schema_->kind + " schema");
  const toml::node* n = root_of(root_).get(name);
  if (!n) return Table(*this, *s, nullptr, 0, variant);
  return Table(*this, *s, n->as_table(), line_of(n->source()), variant);
}

std::vector<Table> Document::tables(const std::string& name) const {
  const Section* s = schema_->section(name);
  if (!s || !s->array) throw std::logic_error("config: no [[" + name + "]] in the " + schema_->kind + " schema");
  std::vector<Table> out;
  const toml::node* n = root_of(root_).get(name);
  if (!n) return out;
  for (const toml::node& e : *n->as_array()) out.push_back(Table(*this, *s, e.as_table(), line_of(e.source()), ""));
  return out;
}

// ---- table -------------------------------------------------------------------------------

Table::Table(const Document& doc, const Section& section, const void* t, int line, std::string variant)
    : file_(doc.path()), dir_(fs::path(doc.path()).parent_path().string()), section_(&section), t_(t), line_(line),
      variant_(std::move(variant)) {
  const toml::table* tt = as_table(t_);
  Errors errs(file_);
  const std::string prefix = "key '" + section.name + ".";
  for (const Key& k : section.keys) keys_.push_back(&k);
  if (!section.variants.empty()) {
    if (section.selector_inside() && tt) {
      // the selector first: the other keys are judged against its variant
      const Key& sel = spec(section.selector);
      const toml::node* n = tt->get(sel.name);
      const std::string e = n ? value_error(sel, *n, dir_) : "missing (required: " + sel.doc + "; " + sel.expectation() + ")";
      if (!e.empty()) {
        errs.add(n ? line_of(n->source()) : line_, prefix + sel.name + "': " + e);
        errs.throw_if_any();
      }
      variant_ = n->value<std::string>().value();
    }
    if (tt || !variant_.empty()) {
      const Variant* v = section.variant(variant_);
      if (!v) throw std::logic_error("config: [" + section.name + "] has no variant '" + variant_ + "'");
      for (const Key& k : v->keys) keys_.push_back(&k);
    }
  }
  if (!tt) return;
  std::vector<std::string> names;
  for (const Key* k : keys_) names.push_back(k->name);
  for (auto&& [kk, v] : *tt) {
    const std::string name(kk.str());
    if (std::find(names.begin(), names.end(), name) != names.end()) continue;
    std::string msg = "unknown key";
    const std::string near = closest(name, names);
    bool elsewhere = false;
    for (const Variant& var : section.variants) {
      for (const Key& k : var.keys) elsewhere = elsewhere || k.name == name;
    }
    if (elsewhere) {
      msg += " for " + section.selector + " = '" + variant_ + "' (allowed: " + join(names, ", ") + ")";
    } else if (!near.empty()) {
      msg += " (did you mean '" + near + "'?)";
    } else {
      msg += " (allowed: " + join(names, ", ") + ")";
    }
    errs.add(line_of(kk.source()), prefix + name + "': " + msg);
  }
  for (const Key* k : keys_) {
    const toml::node* n = tt->get(k->name);
    if (!n) {
      if (k->need == Need::required) errs.add(line_, prefix + k->name + "': missing (required: " + k->doc + "; " + k->expectation() + ")");
      continue;
    }
    const std::string e = value_error(*k, *n, dir_);
    if (!e.empty()) errs.add(line_of(n->source()), prefix + k->name + "': " + e);
  }
  errs.throw_if_any();
}

const Key& Table::spec(const std::string& key, Type type) const {
  const Key& k = spec(key);
  const bool ok = k.type == type || (type == Type::text && k.type == Type::choice);
  if (!ok) throw std::logic_error("config: key '" + key_name(key) + "' read as another type than its schema's");
  return k;
}

const Key& Table::spec(const std::string& key) const {
  for (const Key* k : keys_) {
    if (k->name == key) return *k;
  }
  throw std::logic_error("config: key '" + key_name(key) + "' is not in the schema" + (variant_.empty() ? "" : " of " + variant_));
}

const void* Table::node(const std::string& key) const {
  spec(key);
  return t_ ? as_table(t_)->get(key) : nullptr;
}

bool Table::has(const std::string& key) const { return node(key) != nullptr; }

int Table::line(const std::string& key) const {
  const auto* n = static_cast<const toml::node*>(node(key));
  return n ? line_of(n->source()) : line_;
}

namespace {
[[noreturn]] void no_value(const std::string& key) {
  throw std::logic_error("config: key '" + key + "' read while absent and without a default (ask has() first)");
}
}  // namespace

double Table::number(const std::string& key) const {
  const Key& k = spec(key, Type::number);
  if (const auto* n = static_cast<const toml::node*>(node(key))) return as_double(*n);
  if (!k.has_default) no_value(key_name(key));
  return k.default_number;
}

std::int64_t Table::integer(const std::string& key) const {
  const Key& k = spec(key, Type::integer);
  if (const auto* n = static_cast<const toml::node*>(node(key))) return n->value<std::int64_t>().value();
  if (!k.has_default) no_value(key_name(key));
  return static_cast<std::int64_t>(k.default_number);
}

bool Table::boolean(const std::string& key) const {
  const Key& k = spec(key, Type::boolean);
  if (const auto* n = static_cast<const toml::node*>(node(key))) return n->value<bool>().value();
  if (!k.has_default) no_value(key_name(key));
  return k.default_number != 0;
}

std::string Table::text(const std::string& key) const {
  const Key& k = spec(key, Type::text);
  if (const auto* n = static_cast<const toml::node*>(node(key))) return n->value<std::string>().value();
  if (!k.has_default) no_value(key_name(key));
  return k.default_text;
}

std::vector<double> Table::numbers(const std::string& key) const {
  spec(key, Type::numbers);
  const auto* n = static_cast<const toml::node*>(node(key));
  if (!n) no_value(key_name(key));
  std::vector<double> out;
  for (const toml::node& e : *n->as_array()) out.push_back(as_double(e));
  return out;
}

std::vector<std::string> Table::texts(const std::string& key) const {
  const Key& k = spec(key, Type::texts);
  const auto* n = static_cast<const toml::node*>(node(key));
  if (!n) {
    if (!k.has_default) no_value(key_name(key));
    return {k.default_text};
  }
  if (n->is_string()) return {n->value<std::string>().value()};
  std::vector<std::string> out;
  for (const toml::node& e : *n->as_array()) out.push_back(e.value<std::string>().value());
  return out;
}

std::string Table::path(const std::string& key) const {
  spec(key, Type::path);
  const auto* n = static_cast<const toml::node*>(node(key));
  if (!n) no_value(key_name(key));
  return (fs::path(dir_) / n->value<std::string>().value()).lexically_normal().string();
}

void Table::fail(const std::string& key, const std::string& msg) const {
  throw ConfigError(file_ + ":" + std::to_string(line(key)) + ": key '" + key_name(key) + "': " + msg);
}

void Table::fail_table(const std::string& msg) const {
  const std::string name = section_->array ? "[[" + section_->name + "]]" : "[" + section_->name + "]";
  throw ConfigError(file_ + (line_ > 0 ? ":" + std::to_string(line_) : "") + ": " + name + ": " + msg);
}

std::string fmt(double v) {
  std::ostringstream o;
  o << v;
  return o.str();
}

}  // namespace hinf::config
