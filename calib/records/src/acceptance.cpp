// Acceptance limits: the parser (fuzzed: tests/fuzz/fuzz_acceptance.cpp,
// which compiles this file alone) and the PASS/FAIL evaluation.
#include "rig/records/acceptance.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace rig::records {

bool AcceptanceLimits::empty() const {
  for (const auto& t : term)
    if (t) return false;
  return noise.empty();
}

AcceptanceLimits read_acceptance_table(TomlSection& s) {
  AcceptanceLimits a;
  a.source = s.file();
  if (const auto k = s.number_in("k", 0, 10, "sigma", false)) a.k = *k;
  for (int i = 0; i < kNumParams; ++i) {
    const std::string name(kParamNames[i]);
    a.term[static_cast<size_t>(i)] = s.non_negative(name, true);
  }
  for (const NoiseLimitKind& n : kNoiseLimitKinds)
    if (const auto v = s.non_negative(n.key, true)) a.noise[n.key] = *v;
  return a;
}

AcceptanceLimits parse_acceptance_text(const std::string& text, const std::string& file) {
  const toml::table root = parse_toml(text, file);
  TomlSection top(root, file, "", KeyNames::bracketed);
  const toml::table* t = top.table("acceptance");
  if (!t)
    throw InputError(file +
                     ": no [acceptance] table; write the limits under [acceptance] "
                     "(calib/README.md \"Acceptance limits\")");
  top.finish();
  TomlSection s(*t, file, "acceptance", KeyNames::bracketed);
  AcceptanceLimits a = read_acceptance_table(s);
  s.finish();
  if (a.empty())
    throw InputError(file +
                     ": [acceptance] sets no limit; give a term (dKax = 300 ppm ...) or "
                     "a noise figure (arw, vrw)");
  return a;
}

AcceptanceLimits load_acceptance_file(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw InputError(file.string() + ": cannot open the acceptance file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_acceptance_text(ss.str(), file.string());
}

namespace {

void finish_term(AcceptanceTerm& t, double k) {
  if (!t.estimate) {
    t.pass = false;
    return;
  }
  t.margin = t.limit - (std::abs(*t.estimate) + k * t.sigma.value_or(0.0));
  t.pass = t.margin >= 0;
}

}  // namespace

Acceptance evaluate_acceptance(const AcceptanceLimits& limits, const ParamVec& value,
                               const ParamVec& sigma, const std::vector<NoiseFigure>& noise) {
  Acceptance a;
  a.k = limits.k;
  a.source = limits.source;
  for (int i = 0; i < kNumParams; ++i) {
    const auto& lim = limits.term[static_cast<size_t>(i)];
    if (!lim) continue;
    const double u = param_unit_si(i);
    AcceptanceTerm t{std::string(kParamNames[i]),
                     std::string(param_unit_name(i)),
                     value[i] / u,
                     sigma[i] / u,
                     *lim,
                     0,
                     false,
                     ""};
    finish_term(t, a.k);
    a.terms.push_back(t);
  }
  for (const NoiseLimitKind& kind : kNoiseLimitKinds) {
    const auto lim = limits.noise.find(kind.key);
    if (lim == limits.noise.end()) continue;
    for (int axis = 0; axis < 3; ++axis) {
      AcceptanceTerm t{std::string(kind.key) + "_" + "xyz"[axis],
                       kind.unit,
                       std::nullopt,
                       std::nullopt,
                       lim->second,
                       0,
                       false,
                       ""};
      // The Allan figure where the run has one (it is measured over the
      // static windows, with its own interval), the solver's otherwise.
      const NoiseFigure* use = nullptr;
      for (const NoiseFigure& f : noise)
        if (f.name == kind.key && f.axis == axis && (!use || f.source == "allan")) use = &f;
      if (use) {
        t.estimate = use->value / kind.unit_si;
        t.sigma = use->sigma.value_or(0.0) / kind.unit_si;
        t.figure_source = use->source;
      }
      finish_term(t, a.k);
      a.terms.push_back(t);
    }
  }
  a.pass = !a.terms.empty();
  for (const auto& t : a.terms) a.pass = a.pass && t.pass;
  return a;
}

nlohmann::json acceptance_json(const Acceptance& a) {
  nlohmann::json terms = nlohmann::json::array();
  for (const auto& t : a.terms) {
    auto opt = [](const std::optional<double>& v) {
      return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
    };
    terms.push_back({{"name", t.name},
                     {"estimate", opt(t.estimate)},
                     {"sigma", opt(t.sigma)},
                     {"limit", t.limit},
                     {"unit", t.unit},
                     {"margin", t.estimate ? nlohmann::json(t.margin) : nlohmann::json(nullptr)},
                     {"pass", t.pass}});
    if (!t.figure_source.empty()) terms.back()["source"] = t.figure_source;
  }
  return {{"format", "rig-acceptance/1"},
          {"k", a.k},
          {"verdict", a.pass ? "PASS" : "FAIL"},
          {"limits", a.source},
          {"terms", terms}};
}

std::string acceptance_text(const Acceptance& a) {
  std::string out;
  char line[256];
  std::snprintf(line, sizeof line, "acceptance (|estimate| + %g sigma <= limit; limits %s)\n", a.k,
                a.source.c_str());
  out += line;
  std::snprintf(line, sizeof line, "%-6s %-12s %14s %12s %12s %12s  %s\n", "term", "unit",
                "estimate", "sigma", "limit", "margin", "");
  out += line;
  int failed = 0;
  for (const auto& t : a.terms) {
    if (!t.pass) ++failed;
    if (t.estimate)
      std::snprintf(line, sizeof line, "%-6s %-12s %14.6f %12.6f %12.6g %12.6f  %s%s%s%s\n",
                    t.name.c_str(), t.unit.c_str(), *t.estimate, t.sigma.value_or(0.0), t.limit,
                    t.margin, t.pass ? "PASS" : "FAIL", t.figure_source.empty() ? "" : " (",
                    t.figure_source.c_str(), t.figure_source.empty() ? "" : ")");
    else
      std::snprintf(line, sizeof line, "%-6s %-12s %14s %12s %12.6g %12s  FAIL (not measured)\n",
                    t.name.c_str(), t.unit.c_str(), "-", "-", t.limit, "-");
    out += line;
  }
  std::snprintf(line, sizeof line, "verdict: %s (%d of %zu terms fail)\n", a.pass ? "PASS" : "FAIL",
                failed, a.terms.size());
  out += line;
  return out;
}

std::string acceptance_text(const nlohmann::json& doc) {
  if (!doc.is_object() || doc.value("format", "") != "rig-acceptance/1" || !doc.contains("terms") ||
      !doc["terms"].is_array())
    return "";
  Acceptance a;
  try {
    a.k = doc.value("k", 2.0);
    a.pass = doc.value("verdict", "") == "PASS";
    a.source = doc.value("limits", "");
    for (const auto& t : doc["terms"]) {
      AcceptanceTerm term;
      term.name = t.value("name", "");
      term.unit = t.value("unit", "");
      if (t.contains("estimate") && t["estimate"].is_number()) term.estimate = t["estimate"];
      if (t.contains("sigma") && t["sigma"].is_number()) term.sigma = t["sigma"];
      term.limit = t.value("limit", 0.0);
      term.margin = t.contains("margin") && t["margin"].is_number() ? t["margin"].get<double>() : 0;
      term.pass = t.value("pass", false);
      term.figure_source = t.value("source", "");
      a.terms.push_back(term);
    }
  } catch (const nlohmann::json::exception&) {
    return "";
  }
  return acceptance_text(a);
}

}  // namespace rig::records
