// The schema of a config file kind (sections, keys, types, units, ranges, defaults, docs) and
// the strict reader that checks a TOML file against it. Every message has the form
//   FILE:LINE: key 'SECTION.KEY': WHAT   (one line per mistake; all mistakes of a table at once)
// so the same mistake reads the same in every program that reads the file.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace hinf::config {

// Bad input: a file, a key, a value (the message names file, line and key).
struct ConfigError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// An interval of allowed values; an infinite end is unbounded.
struct Range {
  double lo = -HUGE_VAL, hi = HUGE_VAL;
  bool lo_open = false, hi_open = false;
  Range lt(double v) const { Range r = *this; r.hi = v; r.hi_open = true; return r; }
  Range le(double v) const { Range r = *this; r.hi = v; r.hi_open = false; return r; }
  bool contains(double v) const;
  // "> 0 and <= 10 H", "1..64"
  std::string text(const std::string& unit, bool integer) const;
};
inline Range gt(double v) { Range r; r.lo = v; r.lo_open = true; return r; }
inline Range ge(double v) { Range r; r.lo = v; return r; }
inline Range any() { return Range{}; }
inline Range within(double lo, double hi) { return ge(lo).le(hi); }  // [lo, hi]

enum class Type { number, integer, boolean, text, choice, path, numbers, texts };  // texts: a string or an array of them
enum class Need { required, optional, derived };  // derived: absent -> the loader computes it (`absent` says how)

struct Key {
  std::string name;
  Type type = Type::number;
  std::string unit;  // "" = dimensionless
  Range range;       // number, integer, every element of numbers
  Need need = Need::required;
  bool has_default = false;
  double default_number = 0;  // number, integer, boolean (0/1)
  std::string default_text;   // text, choice, texts (one string)
  std::string absent;         // optional without default / derived: what absence means
  std::vector<std::string> choices;
  std::vector<std::pair<std::string, std::string>> old_spellings;  // value no longer accepted -> its spelling now
  std::string doc;

  Key or_default(double v) const;
  Key or_text(const char* v) const;
  Key or_bool(bool v) const;
  Key optional(const std::string& meaning) const;  // no default: the loader asks has()
  Key derived(const std::string& how) const;
  // "a number > 0 and <= 10 H", "one of 'rpm', 'rad/s'", ...
  std::string expectation() const;
  std::string default_shown() const;  // as written in a file: 0.5, "paper", true; or `absent`
};
Key number(const std::string& name, const std::string& unit, Range r, const std::string& doc);
Key integer(const std::string& name, const std::string& unit, Range r, const std::string& doc);
Key boolean(const std::string& name, const std::string& doc);
Key text(const std::string& name, const std::string& doc);
Key choice(const std::string& name, std::vector<std::string> values, const std::string& doc);
Key path(const std::string& name, const std::string& doc);
Key numbers(const std::string& name, const std::string& unit, Range element, const std::string& doc);
Key texts(const std::string& name, const std::string& doc);

// A set of keys valid when a selector has one value ([[fault]] kind = "open_phase", the
// controller of family = "robust").
struct Variant {
  std::string value, doc;
  std::vector<Key> keys;
};

struct Section {
  std::string name, doc;
  bool required = true;
  bool array = false;         // [[name]]: an array of tables
  std::vector<Key> keys;      // valid in every variant
  std::string selector;       // the key choosing the variant: in this table ("kind") or elsewhere ("design.family")
  std::vector<Variant> variants;
  const Variant* variant(const std::string& value) const;
  bool selector_inside() const { return !selector.empty() && selector.find('.') == std::string::npos; }
};

struct Schema {
  std::string kind;  // "motor", "board", "design", "scenario"
  std::string doc;
  std::vector<Section> sections;
  const Section* section(const std::string& name) const;
};

class Table;

// A parsed file whose sections have been checked against its schema (unknown, missing, shape).
class Document {
 public:
  Document(const std::string& path, const Schema& schema);
  const std::string& path() const { return path_; }
  const Schema& schema() const { return *schema_; }
  bool has(const std::string& section) const;
  // One table, every key checked (all mistakes of the table in one ConfigError). An absent optional
  // section gives a Table with present() == false whose keys are absent (defaults apply).
  // `variant`: for a section whose selector is outside the table (controller: design.family).
  Table table(const std::string& section, const std::string& variant = "") const;
  // The entries of [[section]] (none when absent), each checked like table().
  std::vector<Table> tables(const std::string& section) const;

 private:
  std::string path_;
  const Schema* schema_;
  std::shared_ptr<const void> root_;  // toml::table (toml++ stays out of this header)
};

class Table {
 public:
  bool present() const { return t_ != nullptr; }
  int line() const { return line_; }
  const std::string& variant() const { return variant_; }
  bool has(const std::string& key) const;
  int line(const std::string& key) const;  // the key's line, else the table's
  // Values: the file's, else the schema's default. Reading an absent key without a default is a
  // programming error (std::logic_error): ask has() first.
  double number(const std::string& key) const;
  std::int64_t integer(const std::string& key) const;
  bool boolean(const std::string& key) const;
  std::string text(const std::string& key) const;  // text and choice
  std::vector<double> numbers(const std::string& key) const;
  std::vector<std::string> texts(const std::string& key) const;  // one string read as a list of one
  std::string path(const std::string& key) const;  // relative to the file's folder, normalised; the file must exist
  // FILE:LINE: key 'SECTION.KEY': MSG  (LINE: the key's, else the table's)
  [[noreturn]] void fail(const std::string& key, const std::string& msg) const;
  // FILE:LINE: [SECTION]: MSG
  [[noreturn]] void fail_table(const std::string& msg) const;
  std::string key_name(const std::string& key) const { return section_->name + "." + key; }

 private:
  friend class Document;
  Table(const Document& doc, const Section& section, const void* t, int line, std::string variant);
  const Key& spec(const std::string& key) const;
  const Key& spec(const std::string& key, Type type) const;  // and read as that type
  const void* node(const std::string& key) const;
  std::string file_, dir_;
  const Section* section_;
  const void* t_;  // toml::table or nullptr
  int line_;
  std::string variant_;
  std::vector<const Key*> keys_;  // the keys valid in this table (common + variant)
};

// Value in a message: 6 significant digits (1e+30, 0.00359).
std::string fmt(double v);

}  // namespace hinf::config
