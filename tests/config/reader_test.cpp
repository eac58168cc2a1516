// The schema reader itself: number spelling of the generated headers, range texts, the shape
// of a file (sections, arrays of tables), defaults, and the programming errors it refuses.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>

#include "config/header.h"
#include "config/reader.h"
#include "config/schemas.h"

namespace hinf::config {
namespace {

namespace fs = std::filesystem;

TEST(Repr, PythonStyleShortestRoundTrip) {
  // the spelling of repr() in Python 3 for these values
  const std::pair<double, const char*> cases[] = {
      {0.00359, "0.00359"}, {1.1e-06, "1.1e-06"}, {170e6, "170000000.0"}, {1e16, "1e+16"}, {1e15, "1000000000000000.0"},
      {1e-4, "0.0001"}, {1e-5, "1e-05"}, {1.5 * 24.5e-3, "0.036750000000000005"}, {-0.0, "-0.0"}, {0.0, "0.0"},
      {5e-324, "5e-324"}, {1.7976931348623157e308, "1.7976931348623157e+308"}, {-2.5, "-2.5"}, {123456.789, "123456.789"}};
  for (const auto& [v, text] : cases) EXPECT_EQ(repr(v), text) << text;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> mant(-10, 10);
  std::uniform_int_distribution<int> exp10(-300, 300);
  for (int i = 0; i < 20000; ++i) {
    const double v = mant(rng) * std::pow(10.0, exp10(rng));
    EXPECT_EQ(std::strtod(repr(v).c_str(), nullptr), v) << repr(v);
  }
}

TEST(Range, Text) {
  EXPECT_EQ(gt(0).le(10).text("H", false), "> 0 and <= 10 H");
  EXPECT_EQ(ge(0).text("", false), ">= 0");
  EXPECT_EQ(gt(-0.5).lt(0.5).text("", false), "> -0.5 and < 0.5");
  EXPECT_EQ(within(1, 60000).text("ms", true), "1..60000 ms");
  EXPECT_EQ(any().text("rad", false), "");
  EXPECT_TRUE(gt(0).le(10).contains(10));
  EXPECT_FALSE(gt(0).le(10).contains(0));
}

class Shape : public ::testing::Test {
 protected:
  Shape() {
    schema_.kind = "test";
    schema_.sections = {{"a", "section a", true, false,
                         {number("x_m", "m", gt(0).le(1), "length").or_default(0.5), number("y_m", "m", any(), "other").optional("none"),
                          numbers("v", "", ge(0), "values")},
                         "", {}},
                        {"e", "entries", false, true, {integer("n", "", within(0, 3), "index")}, "", {}}};
  }
  std::string error_of(const std::string& text) {
    // one file per test case: ctest runs the cases as parallel processes
    const fs::path p = fs::temp_directory_path() /
                       (std::string("hinf_config_shape_") + ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".toml");
    std::ofstream(p) << text;
    path_ = p.string();
    try {
      Document d(path_, schema_);
      d.table("a");
      d.tables("e");
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "";
  }
  Schema schema_;
  std::string path_;
};

TEST_F(Shape, SectionsAndArrays) {
  EXPECT_EQ(error_of("[a]\nv = [1.0]\n[[e]]\nn = 1\n[[e]]\nn = 2\n"), "");
  EXPECT_EQ(error_of("[a]\nv = [1.0]\n[e]\nn = 1\n"), path_ + ":3: 'e' must be an array of tables ([[e]])");
  EXPECT_EQ(error_of("v = [1.0]\n[a]\nv = [1.0]\n"), path_ + ":1: key 'v' is outside every section (sections: [a], [[e]])");
  EXPECT_EQ(error_of("[zzz]\n"), path_ + ": missing section [a] (section a)\n" + path_ + ":1: unknown section [zzz] (sections: [a], [[e]])");
  EXPECT_EQ(error_of("[a]\nv = [1.0, -2.0]\n"), path_ + ":2: key 'a.v': element 2 of 2 must be >= 0 (got -2)");
  EXPECT_EQ(error_of("[a]\nv = [1.0]\n[[e]]\nn = 4\n"), path_ + ":4: key 'e.n': must be 0..3 (got 4)");
  EXPECT_EQ(error_of("[a]\nv = [1.0]\nx_m = inf\n"), path_ + ":3: key 'a.x_m': must be finite (got inf)");
  EXPECT_EQ(error_of("[a]\nv = [1.0]\nx_m = 9007199254740993\n"), path_ + ":3: key 'a.x_m': must be > 0 and <= 1 m (got 9.0072e+15)");
  EXPECT_EQ(error_of("[a]\nv = [1.0]\nq = 1\n"), path_ + ":3: key 'a.q': unknown key (allowed: x_m, y_m, v)");
  EXPECT_NE(error_of("[a]\nv = = 1\n").find(path_ + ":2: TOML syntax error (column "), std::string::npos);
}

TEST_F(Shape, DefaultsAndProgrammingErrors) {
  ASSERT_EQ(error_of("[a]\nv = [1.0]\n"), "");
  const Document d(path_, schema_);
  const Table a = d.table("a");
  EXPECT_EQ(a.number("x_m"), 0.5);                       // the schema's default
  EXPECT_FALSE(a.has("y_m"));
  EXPECT_THROW(a.number("y_m"), std::logic_error);       // absent, no default: ask has() first
  EXPECT_THROW(a.number("not_in_schema"), std::logic_error);
  EXPECT_THROW(d.table("e"), std::logic_error);          // an array of tables is read with tables()
}

TEST(Schemas, EveryKindHasItsKeyReference) {
  for (const char* kind : {"motor", "board", "design", "scenario"}) {
    const Schema* s = schema_of(kind);
    ASSERT_NE(s, nullptr) << kind;
    const std::string md = keys_markdown(*s);
    for (const Section& sec : s->sections) {
      EXPECT_NE(md.find(sec.name), std::string::npos) << kind << " " << sec.name;
      for (const Key& k : sec.keys) EXPECT_FALSE(k.doc.empty()) << kind << " " << sec.name << "." << k.name;
      for (const Variant& v : sec.variants) {
        for (const Key& k : v.keys) EXPECT_FALSE(k.doc.empty()) << kind << " " << sec.name << "." << k.name;
      }
    }
  }
  EXPECT_EQ(schema_of("nope"), nullptr);
}

}  // namespace
}  // namespace hinf::config
