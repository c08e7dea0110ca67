// The extended error model's names, units, term sets and compensation; see
// term_set.h.
#include "rig/base/term_set.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "rig/base/input_error.h"

namespace rig {

std::optional<int> term_index(std::string_view name) {
  for (int i = 0; i < kNumTerms; ++i)
    if (kTermNames[i] == name) return i;
  return std::nullopt;
}

TermGroup term_group(int i) {
  for (int g = kNumTermGroups - 1; g > 0; --g)
    if (i >= kTermGroups[g].first) return static_cast<TermGroup>(g);
  return TermGroup::core;
}

std::string_view term_unit_name(int i) {
  if (i < kNumParams) return param_unit_name(i);
  switch (term_group(i)) {
    case TermGroup::Ka2:
      return "ug/g^2";
    case TermGroup::lever:
      return "mm";
    case TermGroup::tGA:
      return "ms";
    case TermGroup::gsens:
      return "deg/h/g";
    case TermGroup::core:
      break;
  }
  return "";
}

double term_unit_si(int i) {
  if (i < kNumParams) return param_unit_si(i);
  switch (term_group(i)) {
    case TermGroup::Ka2:
      return kMicroGPerG2;
    case TermGroup::lever:
      return 1e-3;
    case TermGroup::tGA:
      return 1e-3;
    case TermGroup::gsens:
      return kDegPerHourPerG;
    case TermGroup::core:
      break;
  }
  return 1.0;
}

std::string_view term_si_unit_name(int i) {
  if (i < kNumParams) {
    switch (param_kind(i)) {
      case ParamKind::scale_factor:
        return "1";
      case ParamKind::misalignment:
        return "rad";
      case ParamKind::accel_bias:
        return "m/s^2";
      case ParamKind::gyro_bias:
        return "rad/s";
    }
  }
  switch (term_group(i)) {
    case TermGroup::Ka2:
      return "s^2/m";
    case TermGroup::lever:
      return "m";
    case TermGroup::tGA:
      return "s";
    case TermGroup::gsens:
      return "(rad/s)/(m/s^2)";
    case TermGroup::core:
      break;
  }
  return "";
}

TermSet TermSet::parse(std::string_view text, std::string_view what) {
  const std::string valid =
      "valid tokens: core, Ka2, lever, tGA, gsens, all (joined with +, e.g. core+Ka2)";
  uint32_t bits = 0;
  size_t pos = 0;
  while (true) {
    const size_t plus = text.find('+', pos);
    const std::string_view tok =
        text.substr(pos, plus == std::string_view::npos ? std::string_view::npos : plus - pos);
    bool found = false;
    if (tok == "all") {
      bits = (1u << kNumTermGroups) - 1;
      found = true;
    }
    for (int g = 0; g < kNumTermGroups && !found; ++g)
      if (kTermGroups[g].token == tok) {
        bits |= 1u << g;
        found = true;
      }
    if (!found)
      throw InputError(std::string(what) + ": unknown term '" + std::string(tok) + "' in '" +
                       std::string(text) + "'; " + valid);
    if (plus == std::string_view::npos) break;
    pos = plus + 1;
  }
  if (!(bits & 1u))
    throw InputError(std::string(what) + ": '" + std::string(text) +
                     "' leaves out core; every term set holds the 21 core terms: start it with "
                     "core+ (" +
                     valid + ")");
  return TermSet(bits);
}

FixedTerm parse_fixed_term(std::string_view spec, std::string_view what) {
  const std::string w(what), text(spec);
  const size_t eq = spec.find('=');
  if (eq == std::string_view::npos)
    throw InputError(w + ": '" + text + "' is not NAME=VALUE; e.g. --fix tGA=0.0005 (SI)");
  const std::string name(spec.substr(0, eq)), value(spec.substr(eq + 1));
  const auto idx = term_index(name);
  if (!idx)
    throw InputError(w + ": unknown term '" + name +
                     "'; use a term name: dKax ... Bgz, Ka2x Ka2y Ka2z, Lyx Lyy Lyz Lzx Lzy "
                     "Lzz, tGA, Ggxx ... Ggzz");
  char* end = nullptr;
  const double v = std::strtod(value.c_str(), &end);
  if (value.empty() || end != value.c_str() + value.size() || !std::isfinite(v))
    throw InputError(w + ": '" + text + "': the value '" + value +
                     "' is not a finite number; give it in SI (" +
                     std::string(term_si_unit_name(*idx)) + ")");
  return FixedTerm{*idx, v};
}

int TermSet::size() const {
  int n = 0;
  for (int g = 0; g < kNumTermGroups; ++g)
    if (bits_ >> g & 1u) n += kTermGroups[g].count;
  return n;
}

std::vector<int> TermSet::indices() const {
  std::vector<int> out;
  out.reserve(kNumTerms);
  for (int g = 0; g < kNumTermGroups; ++g)
    if (bits_ >> g & 1u)
      for (int i = 0; i < kTermGroups[g].count; ++i) out.push_back(kTermGroups[g].first + i);
  return out;
}

std::vector<std::string> TermSet::names() const {
  std::vector<std::string> out;
  for (int i : indices()) out.emplace_back(kTermNames[i]);
  return out;
}

std::string TermSet::str() const {
  if (bits_ == (1u << kNumTermGroups) - 1) return "all";
  std::string s;
  for (int g = 0; g < kNumTermGroups; ++g)
    if (bits_ >> g & 1u) {
      if (!s.empty()) s += '+';
      s += kTermGroups[g].token;
    }
  return s;
}

bool ExtendedErrors::has_terms_outside(const TermSet& set) const {
  for (int i = kNumParams; i < kNumTerms; ++i)
    if (k[i] != 0.0 && !set.contains(i)) return true;
  return false;
}

void compensate_samples(const ExtendedErrors& e, double first_prev_t_s, std::span<ImuSample> s) {
  const size_t n = s.size();
  if (n == 0) return;
  auto dt_of = [&](size_t k) { return s[k].t_s - (k == 0 ? first_prev_t_s : s[k - 1].t_s); };
  // 1. tGA: the dv labelled t covers [t - dt - tGA, t - tGA] of the true
  //    stream, so the measured cumulative dv is Vm(t) = V(t - tGA) and the
  //    wanted increment over [t - dt, t] is Vm(t + tGA) - Vm(t - dt + tGA),
  //    Vm interpolated by cubic Lagrange between sample ends (extrapolated with the
  //    first / last interval's rate beyond the stream).
  const double lag = e.tGA_s();
  if (lag != 0.0) {
    std::vector<Vec3> cum(n + 1);
    std::vector<double> tt(n + 1);
    cum[0].setZero();
    tt[0] = first_prev_t_s;
    for (size_t k = 0; k < n; ++k) {
      cum[k + 1] = cum[k] + s[k].dv_b;
      tt[k + 1] = s[k].t_s;
    }
    size_t j = 0;  // interval search cursor, monotone
    auto V_at = [&](double t) -> Vec3 {
      if (t <= tt[0]) {  // extrapolate with the first interval's rate
        const double r = (t - tt[0]) / (tt[1] - tt[0]);
        return cum[0] + r * (cum[1] - cum[0]);
      }
      if (t >= tt[n]) {
        const double r = (t - tt[n]) / (tt[n] - tt[n - 1]);
        return cum[n] + r * (cum[n] - cum[n - 1]);
      }
      while (j > 0 && tt[j] > t) --j;
      while (j + 1 < n && tt[j + 1] < t) ++j;
      if (n < 3) {
        const double r = (t - tt[j]) / (tt[j + 1] - tt[j]);
        return cum[j] + r * (cum[j + 1] - cum[j]);
      }
      // Cubic Lagrange through the four sample ends around t.
      const size_t a = std::min(j > 0 ? j - 1 : 0, n - 3);
      Vec3 v = Vec3::Zero();
      for (size_t p = a; p < a + 4; ++p) {
        double l = 1.0;
        for (size_t q = a; q < a + 4; ++q)
          if (q != p) l *= (t - tt[q]) / (tt[p] - tt[q]);
        v += l * cum[p];
      }
      return v;
    };
    Vec3 prev = V_at(tt[0] + lag);
    for (size_t k = 0; k < n; ++k) {
      const Vec3 cur = V_at(tt[k + 1] + lag);
      s[k].dv_b = cur - prev;
      prev = cur;
    }
  }
  // 2. Ka2, 3. lever arms, 4. core inverse, 5. Gg.
  const bool lever = e.lever_y_b() != Vec3::Zero() || e.lever_z_b() != Vec3::Zero();
  const Vec3 Ka2 = e.Ka2();
  const Mat3 Gg = e.Gg();
  const Compensator core(e.core());
  const Mat3 Ma = Mat3::Identity() + e.core().dMa();
  // The body rate of sample k for the lever arms: its gyro errors removed
  // (a 5-arcmin misalignment left in w moves the centripetal term by 0.3 %),
  // g-sensitivity with the measured force (its error is 2nd order). Read
  // before sample k is overwritten.
  auto rate_of = [&](size_t k) -> Vec3 {
    const double d = dt_of(k);
    if (!(d > 0)) return Vec3::Zero();
    return core.dtheta(s[k].dtheta_b - Gg * s[k].dv_b, d) / d;
  };
  Vec3 w_cur = rate_of(0);
  Vec3 w_prev = w_cur;
  for (size_t k = 0; k < n; ++k) {
    const double dt = dt_of(k);
    if (!(dt > 0)) continue;
    Vec3 dv = s[k].dv_b;
    // Ka2 acts on the force at the accelerometer's own position: first.
    if (Ka2 != Vec3::Zero()) {
      // Of the true force: the core errors (a 600 ug bias moves f^2 by
      // 2 f Ba) removed first.
      const Vec3 f = core.dv(dv, dt) / dt;
      for (int i = 0; i < 3; ++i) dv[i] -= Ka2[i] * f[i] * f[i] * dt;
    }
    if (lever) {
      const double dt_next = k + 1 < n ? dt_of(k + 1) : dt;
      const Vec3 w_next = k + 1 < n && dt_next > 0 ? rate_of(k + 1) : w_cur;
      // Change of w across this interval: half the centred difference of
      // the interval means (the means sit at the interval centres).
      const Vec3 dw = 0.5 * (w_next - w_prev);
      for (int i = 1; i < 3; ++i) {
        const Vec3 r = e.accel_position_b(i);
        const Vec3 extra = dw.cross(r) + dt * w_cur.cross(w_cur.cross(r));
        dv[i] -= Ma.row(i).dot(extra);  // accelerometer i senses it through its row
      }
      w_prev = w_cur;
      w_cur = w_next;
    }
    dv = core.dv(dv, dt);
    s[k].dtheta_b = core.dtheta(s[k].dtheta_b - Gg * dv, dt);
    s[k].dv_b = dv;
  }
}

Mat6xT term_jacobian(const Vec3& w, const Vec3& wdot, const Vec3& f, const Vec3& fdot) {
  Mat6xT J = Mat6xT::Zero();
  J(0, dKgx) = w.x();
  J(0, Mgxy) = w.y();
  J(0, Mgxz) = w.z();
  J(1, Mgyx) = w.x();
  J(1, dKgy) = w.y();
  J(1, Mgyz) = w.z();
  J(2, Mgzx) = w.x();
  J(2, Mgzy) = w.y();
  J(2, dKgz) = w.z();
  J(0, Bgx) = 1;
  J(1, Bgy) = 1;
  J(2, Bgz) = 1;
  J(3, dKax) = f.x();
  J(4, Mayx) = f.x();
  J(4, dKay) = f.y();
  J(5, Mazx) = f.x();
  J(5, Mazy) = f.y();
  J(5, dKaz) = f.z();
  J(3, Bax) = 1;
  J(4, Bay) = 1;
  J(5, Baz) = 1;
  for (int i = 0; i < 3; ++i) J(3 + i, Ka2x + i) = f[i] * f[i];
  // Lever: row i of (wdot x r + w x (w x r)) = row i of K r with
  // K = [wdot x] + [w x]^2, for the y (row 4) and z (row 5) accelerometers.
  const Mat3 K = skew(wdot) + skew(w) * skew(w);
  for (int j = 0; j < 3; ++j) {
    J(4, Lyx + j) = K(1, j);
    J(5, Lzx + j) = K(2, j);
  }
  // tGA: the sensed force is f(t - tGA) ~ f - tGA fdot.
  for (int i = 0; i < 3; ++i) J(3 + i, tGA) = -fdot[i];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) J(i, Ggxx + 3 * i + j) = f[j];
  return J;
}

}  // namespace rig
