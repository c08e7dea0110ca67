// The HTML report (report.html) of an emulated run: its sections, the
// acceptance limits of a hand-written acceptance.json, escaping, history.
#include <gtest/gtest.h>

#include <fstream>

#include "rig/calib/report_html.h"
#include "rig/calib/svg_figure.h"
#include "rig/calib/systematic_solver.h"
#include "rig/sim/record.h"
#include "rig/sim/scenario.h"
#include "test_util.h"

using namespace rig;
using namespace rig::calib;
namespace fs = std::filesystem;

namespace {

/// A short emulated paper run, solved, with calibration.json as rigd writes it.
fs::path solved_run(const std::string& name) {
  sim::Scenario s = sim::paper_scenario();
  s.timing.align_s = s.timing.dwell_s = 60;
  s.imu_rate_hz = 50;
  const fs::path dir = test::temp_dir(name);
  sim::FileRunSink sink(dir);
  sim::simulate(s, 1, sink);
  const Run run = read_run(dir);
  const SystematicResult r = solve_systematic(run);
  Calibration cal;
  cal.method = "systematic";
  cal.parameters = r.estimate;
  cal.sigma = r.sigma;
  cal.has_sigma = true;
  write_calibration(dir / "calibration.json", cal, systematic_summary_json(r));
  return dir;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

// rig-acceptance/1 as the records helper writes it: dKax fails, a noise
// figure passes, and a unit string that would be markup if not escaped.
constexpr const char* kAcceptance = R"({"format":"rig-acceptance/1","k":2,"verdict":"FAIL",
 "terms":[{"name":"dKax","estimate":200.1,"sigma":0.5,"limit":150,"unit":"ppm","margin":-51.1,"pass":false},
          {"name":"Bgx","estimate":-0.7,"sigma":0.001,"limit":1.0,"unit":"deg/h","margin":0.298,"pass":true},
          {"name":"ARW_x","estimate":0.00017,"sigma":0.00001,"limit":0.001,"unit":"<script>alert(1)</script>","margin":0.0008,"pass":true}]})";

}  // namespace

// GIVEN a solved run with acceptance.json and temperature.csv
// WHEN its report is written
// THEN report.html holds the verdict, all 21 terms with sigma, the limits
//      and per-term results, the Allan table and the noise cross-check, an
//      empty history, the temperature range, SVG figures, no script and no
//      external resource, and the unit text escaped
TEST(ReportHtml, ShowsVerdictTermsLimitsNoiseAndTemperature) {
  const fs::path dir = solved_run("report-html");
  test::write_text(dir / "acceptance.json", kAcceptance);
  test::write_text(dir / "temperature.csv", "t_s,temp_c\n1,25.00\n2,25.50\n3,26.25\n");
  ReportData d = load_report_data(dir);
  EXPECT_TRUE(d.run_error.empty()) << d.run_error;
  EXPECT_TRUE(d.acceptance_error.empty()) << d.acceptance_error;
  d.generator = "test";
  const fs::path file = write_report_html(dir, std::move(d));
  EXPECT_EQ(file, dir / "report.html");
  const std::string h = slurp(file);
  EXPECT_NE(h.find("Verdict: <b>FAIL</b>"), std::string::npos);
  EXPECT_NE(h.find("<table id=\"term-table\">"), std::string::npos);
  for (int i = 0; i < kNumParams; ++i)
    EXPECT_NE(h.find("<tr><td>" + std::string(kParamNames[i]) + "</td>"), std::string::npos)
        << kParamNames[i];
  EXPECT_NE(h.find("<td>150 ppm</td><td>-51.1</td><td class=\"fail\">FAIL</td>"),
            std::string::npos);
  EXPECT_NE(h.find("<td class=\"pass\">PASS</td>"), std::string::npos);
  EXPECT_NE(h.find("&lt;script&gt;alert(1)&lt;/script&gt;"), std::string::npos);
  EXPECT_EQ(h.find("<script"), std::string::npos);
  EXPECT_EQ(h.find("src="), std::string::npos);
  EXPECT_EQ(h.find("href="), std::string::npos);
  EXPECT_NE(h.find("id=\"allan-table\""), std::string::npos);
  EXPECT_NE(h.find("id=\"noise-crosscheck\""), std::string::npos);
  EXPECT_NE(h.find("No calibrations of this unit are recorded."), std::string::npos);
  EXPECT_NE(h.find("IMU temperature 25.00 to 26.25 degC"), std::string::npos);
  // Figures: dwell fits, Allan, table angles, temperature.
  size_t svgs = 0;
  for (size_t p = h.find("<svg"); p != std::string::npos; p = h.find("<svg", p + 1)) ++svgs;
  EXPECT_EQ(svgs, 4u);
}

// GIVEN a solved run whose calibration.json is a Kalman calibration of
//       core+Ka2 (as rigd writes with [calibration] method = "kalman")
// THEN report.html names the method and the term set, and its term table
//      lists the 21 and Ka2x..Ka2z in ug/g^2 with their sigma
TEST(ReportHtml, ShowsEveryTermOfTheCalibrationsSet) {
  const fs::path dir = solved_run("report-html-ka2");
  Calibration cal = read_calibration(dir / "calibration.json");
  cal.method = "kalman";
  cal.terms = TermSet::parse("core+Ka2");
  cal.extended[Ka2x] = 20 * kMicroGPerG2;
  cal.extended_sigma[Ka2x] = 1.5 * kMicroGPerG2;
  cal.extended[Ka2z] = -3 * kMicroGPerG2;
  cal.extended_sigma[Ka2z] = 0.25 * kMicroGPerG2;
  write_calibration(dir / "calibration.json", cal);
  const std::string h = render_report_html(load_report_data(dir));
  EXPECT_NE(h.find("<td>kalman</td>"), std::string::npos);
  EXPECT_NE(h.find("<td>core+Ka2</td>"), std::string::npos);
  for (int i = 0; i < kNumParams; ++i)
    EXPECT_NE(h.find("<tr><td>" + std::string(kParamNames[i]) + "</td>"), std::string::npos)
        << kParamNames[i];
  EXPECT_NE(h.find("<tr><td>Ka2x</td><td>ug/g^2</td><td>20.000000</td><td>1.500000</td>"),
            std::string::npos)
      << h.substr(h.find("term-table"), 4000);
  EXPECT_NE(h.find("<tr><td>Ka2z</td><td>ug/g^2</td><td>-3.000000</td><td>0.250000</td>"),
            std::string::npos);
  EXPECT_EQ(h.find("<tr><td>Lyx</td>"), std::string::npos);  // not in the set
}

// GIVEN a run without acceptance.json and two past calibrations
// THEN the verdict says there are no limits and the history table lists both
TEST(ReportHtml, WithoutLimitsAndWithHistory) {
  const fs::path dir = solved_run("report-history");
  ReportData d = load_report_data(dir);
  HistoryEntry h1, h2;
  h1.run_id = "20261201T100000Z";
  h1.verdict = "PASS";
  h2.run_id = "20261208T100000Z<b>";
  h2.parameters[0] = 201 * kPpm;
  h2.sigma[0] = 0.5 * kPpm;
  d.history = {h1, h2};
  const std::string h = render_report_html(d);
  EXPECT_NE(h.find("Verdict: <b>NO LIMITS</b>"), std::string::npos);
  EXPECT_NE(h.find("id=\"history-table\""), std::string::npos);
  EXPECT_NE(h.find("20261201T100000Z"), std::string::npos);
  EXPECT_NE(h.find("20261208T100000Z&lt;b&gt;"), std::string::npos);
  EXPECT_NE(h.find("201.0000 &plusmn; 0.5000"), std::string::npos);
  EXPECT_EQ(h.find("No calibrations of this unit"), std::string::npos);
  // The history figure: one panel per term, one 1-sigma bar per calibration.
  const size_t fig = h.find("<svg", h.find("id=\"history-table\""));
  ASSERT_NE(fig, std::string::npos);
  const std::string svg = h.substr(fig, h.find("</svg>", fig) - fig);
  size_t bars = 0;
  for (size_t p = svg.find("class=\"errorbars\""); p != std::string::npos;
       p = svg.find("class=\"errorbars\"", p + 1))
    ++bars;
  EXPECT_EQ(bars, static_cast<size_t>(kNumParams));
}

// GIVEN acceptance.json files with a wrong format, verdict or term
// THEN read_acceptance names the file and the key, and the report says so
TEST(ReportHtml, BadAcceptanceFilesAreNamed) {
  const fs::path dir = test::temp_dir("acceptance-bad");
  auto err = [&](const std::string& text) {
    test::write_text(dir / "acceptance.json", text);
    return test::input_error_of([&] { read_acceptance(dir / "acceptance.json"); });
  };
  EXPECT_NE(err("{").find("acceptance.json: not valid JSON"), std::string::npos);
  EXPECT_NE(err(R"({"format":"x"})").find("\"format\" must be \"rig-acceptance/1\""),
            std::string::npos);
  EXPECT_NE(err(R"({"format":"rig-acceptance/1","k":2,"verdict":"OK","terms":[]})")
                .find("\"verdict\" must be \"PASS\" or \"FAIL\""),
            std::string::npos);
  EXPECT_NE(err(R"({"format":"rig-acceptance/1","k":2,"verdict":"PASS","terms":[{"name":"dKax"}]})")
                .find("acceptance.json: terms[0]: \"estimate\" must be a number"),
            std::string::npos);
}

// GIVEN a directory that is not a run
// THEN the report still renders, saying the recording is missing
TEST(ReportHtml, AMissingRecordingIsSaid) {
  const fs::path dir = test::temp_dir("report-empty");
  const ReportData d = load_report_data(dir);
  EXPECT_FALSE(d.run);
  const std::string h = render_report_html(d);
  EXPECT_NE(h.find("Verdict: <b>NOT CALIBRATED</b>"), std::string::npos);
  EXPECT_NE(h.find("recording: "), std::string::npos);
}

// GIVEN a figure with a log axis, a non-positive value and a markup title
// THEN the SVG leaves the value out and escapes the title
TEST(SvgFigure, LogAxesAndEscaping) {
  Figure f;
  f.title = "a < b & \"c\"";
  Panel p;
  p.log_x = p.log_y = true;
  p.series.push_back({"s", {0.1, 1, 10, 100}, {1, 0, 0.1, 0.01}, SeriesStyle::lines, {}});
  f.panels.push_back(p);
  const std::string s = figure_svg(f);
  EXPECT_NE(s.find("a &lt; b &amp; &quot;c&quot;"), std::string::npos);
  EXPECT_EQ(s.find("nan"), std::string::npos);
  EXPECT_EQ(s.find("inf"), std::string::npos);
  // Two runs of usable points: (0.1, 1) alone, then (10, 0.1), (100, 0.01).
  size_t lines = 0;
  for (size_t q = s.find("<polyline"); q != std::string::npos; q = s.find("<polyline", q + 1))
    ++lines;
  EXPECT_EQ(lines, 2u);
}
