// Run outcome against the scenario's expectation (see sim/outcome.h).
#include "sim/outcome.h"

#include <algorithm>
#include <sstream>

namespace hinf::sim {

Outcome outcome(const Scenario& sc, const Metrics& m) {
  Outcome o;
  o.expected = sc.expect_faults;
  o.observed = "none";
  const Fault* first = nullptr;
  for (const Fault& f : m.faults) {
    if (!first || f.t_s < first->t_s) first = &f;  // the earliest; on a tie the one recorded first
  }
  if (first) {
    o.observed = first->name;
    o.t_s = first->t_s;
    o.detail = first->kind;
  }
  o.as_expected = std::find(o.expected.begin(), o.expected.end(), o.observed) != o.expected.end();
  return o;
}

std::string describe(const Outcome& o) {
  std::ostringstream s;
  s.precision(6);
  auto what = [](const std::string& name) { return name == "none" ? std::string("no fault") : "fault " + name; };
  if (o.as_expected) {
    s << what(o.observed);
    if (o.observed != "none") s << " at t = " << o.t_s << " s";
    s << ", as the scenario expects";
  } else {
    s << "expected ";
    for (std::size_t k = 0; k < o.expected.size(); ++k) s << (k ? " or " : "") << what(o.expected[k]);
    s << ", got " << what(o.observed);
    if (o.observed != "none") s << " at t = " << o.t_s << " s (" << o.detail << ")";
  }
  return s.str();
}

}  // namespace hinf::sim
