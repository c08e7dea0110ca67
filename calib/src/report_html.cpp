// The HTML report; see report_html.h.
#include "rig/calib/report_html.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "rig/base/units.h"
#include "rig/calib/html_text.h"
#include "rig/calib/run_figures.h"
#include "rig/calib/svg_figure.h"
#include "rig/proto/atomic_file.h"

namespace rig::calib {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

json read_json_or_null(const fs::path& p) {
  std::ifstream in(p);
  if (!in) return nullptr;
  return json::parse(in, nullptr, false);  // discarded (a bad file) reads as null too
}

std::string text_of(const json& j, const char* key) {
  if (!j.is_object() || !j.contains(key)) return "";
  const json& v = j[key];
  if (v.is_string()) return v.get<std::string>();
  if (v.is_null()) return "";
  return v.dump();
}

std::string tr(std::initializer_list<std::string> cells, bool head = false) {
  std::string o = "<tr>";
  for (const auto& c : cells) o += (head ? "<th>" : "<td>") + c + (head ? "</th>" : "</td>");
  return o + "</tr>\n";
}

const AcceptanceTerm* find_term(const std::optional<Acceptance>& a, std::string_view name) {
  if (!a) return nullptr;
  for (const auto& t : a->terms)
    if (t.name == name) return &t;
  return nullptr;
}

std::string badge(const std::string& verdict) {
  const std::string cls = verdict == "PASS" ? "pass" : verdict == "FAIL" ? "fail" : "none";
  return "<span class=\"badge " + cls + "\">" + html_escape(verdict) + "</span>";
}

constexpr const char* kStyle = R"(<style>
body{font-family:sans-serif;margin:1.5em auto;max-width:1250px;color:#222;background:#fafafa}
h1{font-size:1.5em}h2{font-size:1.2em;border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.5em 0;font-size:.9em;background:#fff}
th,td{border:1px solid #ccc;padding:.25em .6em;text-align:right}th{background:#eee}
td:first-child,th:first-child{text-align:left}
.badge{display:inline-block;padding:.15em .7em;border-radius:.3em;font-weight:bold;color:#fff}
.pass{background:#2a7d2a}.fail{background:#b32020}.none{background:#777}
td.pass,td.fail{color:#fff;text-align:center}.note{color:#666;font-size:.9em}
.missing{color:#8a5a00}svg{max-width:100%;height:auto;background:#fff;border:1px solid #ddd}
</style>
)";

void summary_section(std::string& o, const ReportData& d, const std::string& verdict) {
  o += "<section id=\"summary\"><h2>Summary</h2>\n<table>\n";
  auto row = [&](const std::string& k, const std::string& v) {
    if (!v.empty()) o += tr({k, html_escape(v)});
  };
  row("run", d.run_id);
  row("state", text_of(d.outcome, "state"));
  row("reason", text_of(d.outcome, "reason"));
  if (d.run_meta.is_object() && d.run_meta.contains("plan") && d.run_meta["plan"].is_object())
    row("plan", text_of(d.run_meta["plan"], "name"));
  row("serial", text_of(d.run_meta, "serial"));
  row("model", text_of(d.run_meta, "model"));
  row("started", text_of(d.run_meta, "started"));
  row("ended", text_of(d.outcome, "ended"));
  row("rigd version", text_of(d.run_meta, "rigd_version"));
  if (d.run) {
    const Run& r = *d.run;
    row("site", fmt("latitude %.6f deg", r.info.site.latitude_rad / kDeg) +
                    fmt(", height %.1f m", r.info.site.height_m) +
                    fmt(", g %.6f m/s^2", r.info.site.gravity_mps2));
    row("IMU", fmt("%.0f Hz, ", r.info.imu_rate_hz) + std::to_string(r.imu.size()) + " samples" +
                   fmt(", %.1f s", r.imu.empty() ? 0.0 : r.imu.back().t_s - r.imu.front().t_s));
    row("steps", std::to_string(r.steps.size()));
  }
  if (d.calibration) {
    row("method", d.calibration->method);
    row("terms", d.calibration->terms.str());
    if (d.calibration->forced) row("forced", "yes: " + d.calibration->reason);
    row("iterations", text_of(d.calibration_json, "iterations"));
    row("noise-model factor", text_of(d.calibration_json, "noise_model_factor"));
  }
  o += tr({"verdict", badge(verdict)});
  o += "</table>\n";
  o += "<p id=\"verdict\">Verdict: <b>" + html_escape(verdict) + "</b>";
  if (d.acceptance)
    o += fmt(" (each term: |estimate| + %g sigma &lt;= limit)", d.acceptance->k);
  else if (d.calibration)
    o += " <span class=\"note\">(no acceptance limits for this run: acceptance.json absent)</span>";
  o += "</p>\n";
  for (const auto& [what, err] :
       {std::pair<const char*, const std::string&>{"recording", d.run_error},
        {"calibration.json", d.calibration_error},
        {"acceptance.json", d.acceptance_error},
        {"temperature.csv", d.temperature_error}})
    if (!err.empty())
      o += "<p class=\"missing\">" + std::string(what) + ": " + html_escape(err) + "</p>\n";
  if (d.outcome.is_object() && d.outcome.contains("solve_problems") &&
      d.outcome["solve_problems"].is_array()) {
    o += "<p>The quality checks refused the calibration:</p><ul>\n";
    for (const auto& p : d.outcome["solve_problems"])
      o += "<li>" + html_escape(p.is_string() ? p.get<std::string>() : p.dump()) + "</li>\n";
    o += "</ul>\n";
  }
  o += "</section>\n";
}

void terms_section(std::string& o, const ReportData& d) {
  o += "<section id=\"terms\"><h2>Calibrated terms</h2>\n";
  if (!d.calibration) {
    o += "<p class=\"missing\">No calibration: " + html_escape(d.calibration_error) + "</p>\n";
    o += "</section>\n";
    return;
  }
  const Calibration& c = *d.calibration;
  o += "<table id=\"term-table\">\n";
  o += tr({"term", "unit", "estimate", "sigma (1&sigma;)", "limit", "margin", "result"}, true);
  // Every term of the calibration's set: the 21, then the extended ones.
  const TermVec value = c.all_errors().k;
  TermVec sigma = c.extended_sigma;
  sigma.head<kNumParams>() = c.sigma;
  for (int i : c.terms.indices()) {
    const double u = term_unit_si(i);
    const AcceptanceTerm* t = find_term(d.acceptance, kTermNames[i]);
    std::string limit = "&ndash;", margin = "&ndash;", result = "<td>&ndash;</td>";
    if (t) {
      limit = fmt("%.6g", t->limit) + " " + html_escape(t->unit);
      margin = fmt("%.6g", t->margin);
      result = std::string("<td class=\"") + (t->pass ? "pass\">PASS" : "fail\">FAIL") + "</td>";
    }
    o += "<tr><td>" + std::string(kTermNames[i]) + "</td><td>" + std::string(term_unit_name(i)) +
         "</td><td>" + fmt("%.6f", value[i] / u) + "</td><td>" +
         (c.has_sigma ? fmt("%.6f", sigma[i] / u) : std::string("&ndash;")) + "</td><td>" + limit +
         "</td><td>" + margin + "</td>" + result + "</tr>\n";
  }
  o += "</table>\n";
  if (d.acceptance) {
    // Limits on other figures (noise) beside the calibration's terms.
    std::string extra;
    for (const auto& t : d.acceptance->terms) {
      bool is_param = false;
      for (int i : c.terms.indices()) is_param |= t.name == kTermNames[i];
      if (is_param) continue;
      extra += "<tr><td>" + html_escape(t.name) + "</td><td>" + html_escape(t.unit) + "</td><td>" +
               fmt("%.6g", t.estimate) + "</td><td>" + fmt("%.6g", t.sigma) + "</td><td>" +
               fmt("%.6g", t.limit) + "</td><td>" + fmt("%.6g", t.margin) + "</td>" +
               std::string("<td class=\"") + (t.pass ? "pass\">PASS" : "fail\">FAIL") +
               "</td></tr>\n";
    }
    if (!extra.empty())
      o += "<p>Other limits of acceptance.json:</p>\n<table id=\"other-limits\">\n" +
           tr({"figure", "unit", "estimate", "sigma", "limit", "margin", "result"}, true) + extra +
           "</table>\n";
  }
  o += "</section>\n";
}

void fits_section(std::string& o, const ReportData& d) {
  o += "<section id=\"dwell-fits\"><h2>Dwell fits</h2>\n";
  const json& fits = d.calibration_json.is_object() && d.calibration_json.contains("fits")
                         ? d.calibration_json["fits"]
                         : json();
  if (fits.is_array() && !fits.empty()) {
    o += "<table>\n" + tr({"step", "Y2 E (mm/s&sup2;)", "Y2 N (mm/s&sup2;)", "Y2 U (mm/s&sup2;)",
                           "residual rms E, N, U (mm/s)"},
                          true);
    for (const auto& f : fits) {
      if (!f.is_object()) continue;
      std::string cells[4];
      cells[0] = text_of(f, "step");
      const json& y2 = f.contains("Y2_mps2") ? f["Y2_mps2"] : json();
      for (int a = 0; a < 3; ++a)
        cells[a + 1] = y2.is_array() && y2.size() == 3 && y2[a].is_number()
                           ? fmt("%.5f", 1e3 * y2[a].get<double>())
                           : "";
      std::string rms;
      const json& r = f.contains("residual_rms_mps") ? f["residual_rms_mps"] : json();
      if (r.is_array())
        for (const auto& v : r)
          if (v.is_number()) rms += (rms.empty() ? "" : ", ") + fmt("%.4f", 1e3 * v.get<double>());
      o += tr({html_escape(cells[0]), cells[1], cells[2], cells[3], rms});
    }
    o += "</table>\n";
  }
  if (d.run) {
    try {
      Figure f = dwell_fit_figure(*d.run, Compensator{},
                                  "dwell velocity error and fit (before calibration)");
      f.height_px = std::max(f.height_px, 200 * ((static_cast<int>(f.panels.size()) + 3) / 4));
      o += figure_svg(f);
    } catch (const std::exception& e) {
      o += "<p class=\"missing\">dwell fits: " + html_escape(e.what()) + "</p>\n";
    }
  }
  o += "</section>\n";
}

void noise_section(std::string& o, const ReportData& d) {
  o += "<section id=\"noise\"><h2>Noise: Allan deviation (IEEE Std 952)</h2>\n";
  if (!d.allan) {
    o += "<p class=\"missing\">Allan deviation: " + html_escape(d.allan_error) + "</p></section>\n";
    return;
  }
  const AllanResult& a = *d.allan;
  o += "<p>" + std::to_string(a.windows) + fmt(" static windows, %.0f s in all", a.total_static_s) +
       fmt(", longest %.0f s", a.longest_window_s) +
       ". Intervals are approximate 95 % confidence intervals. Bias instability and rate "
       "random walk need windows of an hour or more.</p>\n";
  o += figure_svg(allan_figure(a, "Allan deviation"));
  const json j = json::parse(allan_json(a));
  o += "<table id=\"allan-table\">\n" + tr({"sensor", "term", "unit", "x", "y", "z"}, true);
  const char* terms[4] = {"Q", "N", "B", "K"};
  for (const char* sensor : {"gyro", "accel"}) {
    for (const char* t : terms) {
      std::string cells[3], unit;
      int k = 0;
      for (const char* ax : {"x", "y", "z"}) {
        const json& c = j[sensor][ax]["coefficients"][t];
        unit = c["unit"].get<std::string>();
        cells[k++] = c["visible"].get<bool>()
                         ? fmt("%.4g", c["value"].get<double>()) + " (" +
                               fmt("%.3g", c["low"].get<double>()) + " &ndash; " +
                               fmt("%.3g", c["high"].get<double>()) + ")"
                         : "not visible";
      }
      o += tr({sensor, t, html_escape(unit), cells[0], cells[1], cells[2]});
    }
  }
  o += "</table>\n";
  // Cross-check: the solver's white-noise densities against the Allan random walks.
  const json& nd = d.calibration_json.is_object() && d.calibration_json.contains("noise_density")
                       ? d.calibration_json["noise_density"]
                       : json();
  if (nd.is_object()) {
    o += "<p>The solver's noise densities (from the dwells' scatter) against the Allan random "
         "walks N:</p>\n<table id=\"noise-crosscheck\">\n" +
         tr({"sensor", "axis", "solver N", "Allan N", "unit", "solver / Allan"}, true);
    for (int s = 0; s < 2; ++s) {
      const json& q = nd[s == 0 ? "gyro_rad2ps" : "accel_m2ps3"];
      const auto& axes = s == 0 ? a.gyro : a.accel;
      const double scale = s == 0 ? 60.0 / kDeg : 60.0;  // to deg/sqrt(h), m/s/sqrt(h)
      for (int ax = 0; ax < 3; ++ax) {
        if (!q.is_array() || q.size() != 3 || !q[ax].is_number()) continue;
        const double solver = std::sqrt(std::max(0.0, q[ax].get<double>()));
        const double allan = axes[ax].coef.N.value;
        o += tr({s == 0 ? "gyro" : "accel", std::string(1, static_cast<char>('x' + ax)),
                 fmt("%.4g", solver * scale), fmt("%.4g", allan * scale),
                 s == 0 ? "deg/sqrt(h)" : "m/s/sqrt(h)",
                 allan > 0 ? fmt("%.3f", solver / allan) : std::string("&ndash;")});
      }
    }
    o += "</table>\n";
  }
  o += "</section>\n";
}

void history_section(std::string& o, const ReportData& d) {
  o += "<section id=\"history\"><h2>History of this unit</h2>\n";
  if (!d.history_error.empty())
    o += "<p class=\"missing\" id=\"history-error\">Calibration records: " +
         html_escape(d.history_error) + "</p>\n";
  if (d.history.empty()) {
    if (d.history_error.empty())
      o += "<p class=\"note\">No calibrations of this unit are recorded.</p>\n";
    o += "</section>\n";
    return;
  }
  o += "<p>" + std::to_string(d.history.size()) + " calibration(s) of this unit" +
       (d.history_source.empty() ? std::string() : " in " + html_escape(d.history_source)) +
       ", oldest first; this run is marked &#9654;.</p>\n";
  o += "<table id=\"history-table\">\n<tr><th>term</th><th>unit</th>";
  for (const auto& h : d.history)
    o += std::string(h.current ? "<th class=\"current\">&#9654; " : "<th>") +
         html_escape(h.run_id) + "<br>" + html_escape(h.time_utc) + "<br>" +
         html_escape(h.verdict) + "</th>";
  o += "</tr>\n";
  for (int i = 0; i < kNumParams; ++i) {
    const double u = param_unit_si(i);
    o += "<tr><td>" + std::string(kParamNames[i]) + "</td><td>" + std::string(param_unit_name(i)) +
         "</td>";
    for (const auto& h : d.history)
      o += "<td>" + fmt("%.4f", h.parameters[i] / u) + " &plusmn; " + fmt("%.4f", h.sigma[i] / u) +
           "</td>";
    o += "</tr>\n";
  }
  o += "</table>\n";
  o += figure_svg(history_figure(d.history, "each term over the calibrations (1-sigma bars)"));
  o += "</section>\n";
}

void table_section(std::string& o, const ReportData& d) {
  o += "<section id=\"table-angles\"><h2>Turntable angles</h2>\n";
  if (d.run)
    o += figure_svg(table_angles_figure(*d.run, "reported turntable angles", 1500));
  else
    o += "<p class=\"missing\">no recording</p>\n";
  o += "</section>\n";
}

void temperature_section(std::string& o, const ReportData& d) {
  o += "<section id=\"temperature\"><h2>Temperature</h2>\n";
  if (d.temperature.empty()) {
    o += "<p class=\"note\">No temperature recorded (temperature.csv absent or empty).</p>"
         "</section>\n";
    return;
  }
  double lo = d.temperature.front().temp_c, hi = lo, sum = 0;
  for (const auto& t : d.temperature) {
    lo = std::min(lo, t.temp_c);
    hi = std::max(hi, t.temp_c);
    sum += t.temp_c;
  }
  o += "<p id=\"temperature-range\">IMU temperature " + fmt("%.2f", lo) + " to " +
       fmt("%.2f degC", hi) +
       fmt(" (mean %.2f degC", sum / static_cast<double>(d.temperature.size())) + ", " +
       std::to_string(d.temperature.size()) + " readings).</p>\n";
  Figure f;
  f.height_px = 300;
  Panel p;
  p.title = "IMU temperature";
  p.xlabel = "sensor time (s)";
  p.ylabel = "degC";
  Series s;
  const size_t step = std::max<size_t>(1, d.temperature.size() / 2000);
  for (size_t i = 0; i < d.temperature.size(); i += step) {
    s.x.push_back(d.temperature[i].t_s);
    s.y.push_back(d.temperature[i].temp_c);
  }
  p.series.push_back(std::move(s));
  f.panels.push_back(std::move(p));
  o += figure_svg(f) + "</section>\n";
}

}  // namespace

Figure history_figure(const std::vector<HistoryEntry>& history, const std::string& title) {
  Figure fig;
  fig.title = title;
  fig.columns = 3;
  fig.width_px = 1500;
  fig.height_px = 2100;
  for (int i = 0; i < kNumParams; ++i) {
    const double u = param_unit_si(i);
    Series s;
    s.style = SeriesStyle::errorbars;
    for (size_t k = 0; k < history.size(); ++k) {
      s.x.push_back(static_cast<double>(k + 1));
      s.y.push_back(history[k].parameters[i] / u);
      s.err.push_back(history[k].sigma[i] / u);
    }
    Panel p;
    p.title = std::string(kParamNames[i]);
    p.xlabel = "calibration #";
    p.ylabel = std::string(param_unit_name(i));
    p.series.push_back(std::move(s));
    fig.panels.push_back(std::move(p));
  }
  return fig;
}

ReportData load_report_data(const fs::path& dir, const Run* run) {
  ReportData d;
  d.run_id = dir.filename().string();
  d.run_meta = read_json_or_null(dir / "rigd-run.json");
  if (d.run_meta.is_object() && d.run_meta.contains("id") && d.run_meta["id"].is_string())
    d.run_id = d.run_meta["id"].get<std::string>();
  d.outcome = read_json_or_null(dir / "outcome.json");
  if (run) {
    d.run = std::shared_ptr<const Run>(std::shared_ptr<const Run>(), run);  // not owned
  } else {
    try {
      d.run = std::make_shared<const Run>(read_run(dir));
    } catch (const std::exception& e) {
      d.run_error = e.what();
    }
  }
  if (fs::exists(dir / "calibration.json")) {
    try {
      d.calibration = read_calibration(dir / "calibration.json");
      d.calibration_json = read_json_or_null(dir / "calibration.json");
    } catch (const std::exception& e) {
      d.calibration_error = e.what();
    }
  } else {
    d.calibration_error =
        "calibration.json absent (the run was not solved or the checks refused it)";
  }
  if (fs::exists(dir / "acceptance.json")) {
    try {
      d.acceptance = read_acceptance(dir / "acceptance.json");
    } catch (const std::exception& e) {
      d.acceptance_error = e.what();
    }
  }
  if (fs::exists(dir / "temperature.csv")) {
    try {
      d.temperature = read_temperature_csv(dir / "temperature.csv");
    } catch (const std::exception& e) {
      d.temperature_error = e.what();
    }
  }
  if (d.run) {
    try {
      d.allan = allan_analysis(*d.run);
    } catch (const std::exception& e) {
      d.allan_error = e.what();
    }
  } else {
    d.allan_error = "no recording";
  }
  return d;
}

std::string render_report_html(const ReportData& d) {
  std::string verdict = d.acceptance    ? d.acceptance->verdict
                        : d.calibration ? std::string("NO LIMITS")
                                        : std::string("NOT CALIBRATED");
  std::string o;
  o.reserve(1 << 20);
  o += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
  o += "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; style-src "
       "'unsafe-inline'; img-src data:\">\n";
  o += "<title>Calibration report " + html_escape(d.run_id) + "</title>\n" + kStyle +
       "</head>\n<body>\n";
  o += "<h1>Calibration report: run " + html_escape(d.run_id) + " " + badge(verdict) + "</h1>\n";
  summary_section(o, d, verdict);
  terms_section(o, d);
  fits_section(o, d);
  noise_section(o, d);
  history_section(o, d);
  table_section(o, d);
  temperature_section(o, d);
  o += "<p class=\"note\">Written by " + html_escape(d.generator.empty() ? "rig" : d.generator) +
       ". Engineering units: ppm, arcsec, ug, deg/h; the run's files hold SI "
       "(proto/rig-run-format.md).</p>\n</body>\n</html>\n";
  return o;
}

fs::path write_report_html(const fs::path& dir, ReportData d) {
  const fs::path file = dir / "report.html";
  write_file_atomic(file, render_report_html(d));
  return file;
}

}  // namespace rig::calib
