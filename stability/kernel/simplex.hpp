// One LP of one piece of the kernel (kernel.hpp): a dense revised simplex with an explicit basis
// inverse, and the tolerances of the kernel's LPs.
//
// Conventions: A is passed transposed, (n, m) row-major, so a column is contiguous. Variables of
// one piece's LP: local structural columns 0..nj-1, then z (nj), then one artificial per row
// (nj + 1 + r).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

namespace {

constexpr double INF = std::numeric_limits<double>::infinity();

// Tolerances of the unit-free LPs, HiGHS's (1e-9) in the other paths.
constexpr double PRIMAL_TOL = 1e-9;
constexpr double DUAL_TOL = 1e-9;
constexpr double PIVOT_TOL = 1e-9;
constexpr double SINGULAR_TOL = 1e-11;
constexpr double FEASIBLE_TOL = 1e-9;  // largest sum of artificials of a feasible equilibrium LP
constexpr int REFACTOR_EVERY = 24;

enum Status { OPTIMAL = 0, UNBOUNDED = 1, INFEASIBLE = 2, REACHED = 3, FAILED = 4 };

// One LP of one piece: a dense revised simplex with an explicit basis inverse.
struct Simplex {
  int m = 0, nj = 0;
  const double* at = nullptr;   // union columns, (n, m)
  const double* rhs = nullptr;  // (m)
  const int* cols = nullptr;    // the piece's union columns (nj)
  double ray[6] = {0, 0, 0, 0, 0, 0};
  bool with_z = false;
  bool z_phase1 = false;  // z priced in phase 1 too (an interval's LP: the ray may start off the piece)
  double zsign = 1.0;     // phase 2 maximizes zsign * z: +1 the exit of the ray, -1 its entry
  std::vector<int> basis;     // m local variables
  std::vector<char> basic;    // per local variable
  std::vector<double> binv;   // m x m, row-major
  std::vector<double> xb, y, alpha, work, sgn;
  int iterations = 0;

  void reset(int m_, int nj_, const double* at_, const double* rhs_, const int* cols_) {
    m = m_, nj = nj_, at = at_, rhs = rhs_, cols = cols_;
    basis.resize(m);
    basic.resize(nj + 1 + m);
    binv.resize(m * m);
    xb.resize(m), y.resize(m), alpha.resize(m), work.resize(2 * m * m);
    sgn.resize(m);
    iterations = 0;
    zsign = 1.0, z_phase1 = false;
    for (int r = 0; r < m; ++r) sgn[r] = rhs[r] < 0.0 ? -1.0 : 1.0;
  }
  int zvar() const { return nj; }
  bool is_art(int v) const { return v > nj; }

  // The local variable's column into out (m).
  void column(int v, double* out) const {
    if (v < nj) {
      std::memcpy(out, at + static_cast<size_t>(cols[v]) * m, sizeof(double) * m);
    } else if (v == nj) {
      for (int r = 0; r < m; ++r) out[r] = r < 6 ? -ray[r] : 0.0;
    } else {
      std::fill(out, out + m, 0.0);
      out[v - nj - 1] = sgn[v - nj - 1];
    }
  }
  double dot_column(int v, const double* w) const {
    if (v < nj) {
      const double* a = at + static_cast<size_t>(cols[v]) * m;
      double s = 0.0;
      for (int r = 0; r < m; ++r) s += w[r] * a[r];
      return s;
    }
    if (v == nj) {
      double s = 0.0;
      for (int r = 0; r < 6; ++r) s -= w[r] * ray[r];
      return s;
    }
    return w[v - nj - 1] * sgn[v - nj - 1];
  }

  // B^-1 from scratch (Gauss-Jordan, partial pivoting) and x_B; false if B is near singular.
  bool factor() {
    double* b = work.data();           // m x m, row-major: b[r*m + c] = B[r][c]
    double* inv = work.data() + m * m;
    for (int c = 0; c < m; ++c) {
      column(basis[c], alpha.data());
      for (int r = 0; r < m; ++r) b[r * m + c] = alpha[r];
    }
    std::fill(inv, inv + m * m, 0.0);
    for (int r = 0; r < m; ++r) inv[r * m + r] = 1.0;
    for (int c = 0; c < m; ++c) {
      int p = c;
      for (int r = c + 1; r < m; ++r)
        if (std::fabs(b[r * m + c]) > std::fabs(b[p * m + c])) p = r;
      double piv = b[p * m + c];
      if (!(std::fabs(piv) > SINGULAR_TOL)) return false;
      if (p != c) {
        for (int k = 0; k < m; ++k) std::swap(b[p * m + k], b[c * m + k]), std::swap(inv[p * m + k], inv[c * m + k]);
      }
      double f = 1.0 / piv;
      for (int k = 0; k < m; ++k) b[c * m + k] *= f, inv[c * m + k] *= f;
      for (int r = 0; r < m; ++r) {
        if (r == c) continue;
        double g = b[r * m + c];
        if (g == 0.0) continue;
        for (int k = 0; k < m; ++k) b[r * m + k] -= g * b[c * m + k], inv[r * m + k] -= g * inv[c * m + k];
      }
    }
    // Bases whose inverse is huge are rejected (ill-conditioned certificates), as in numpy's path.
    double big = 0.0;
    for (int k = 0; k < m * m; ++k) big = std::max(big, std::fabs(inv[k]));
    if (!(big < 1e10)) return false;
    std::memcpy(binv.data(), inv, sizeof(double) * m * m);
    for (int r = 0; r < m; ++r) {
      double s = 0.0;
      for (int c = 0; c < m; ++c) s += binv[r * m + c] * rhs[c];
      xb[r] = s;
    }
    return true;
  }

  // Load a basis of local variables; false if it has duplicates or is singular.
  bool load(const std::vector<int>& vars, bool refactor = true) {
    std::fill(basic.begin(), basic.end(), 0);
    for (int r = 0; r < m; ++r) {
      int v = vars[r];
      if (v < 0 || v > nj + m || basic[v] || (v == nj && !with_z)) return false;
      basic[v] = 1;
      basis[r] = v;
    }
    return !refactor || factor();
  }
  // x_B = B^-1 rhs for a known inverse.
  void set_inverse(const double* inv) {
    std::memcpy(binv.data(), inv, sizeof(double) * m * m);
    for (int r = 0; r < m; ++r) {
      double s = 0.0;
      for (int c = 0; c < m; ++c) s += binv[r * m + c] * rhs[c];
      xb[r] = s;
    }
  }

  // The updated inverse checked against the data: ||B x_B - rhs|| and ||y^T B - c_B|| (phase's
  // costs) tiny. Cheaper than a new factorization, and as strict a test of the certificate.
  bool verify(int phase) {
    double* col = work.data();
    double rs = 1.0;
    for (int r = 0; r < m; ++r) rs = std::max(rs, std::fabs(rhs[r]));
    std::vector<double>& res = alpha;  // scratch: alpha is recomputed before its next use
    std::copy(rhs, rhs + m, res.begin());
    for (int r = 0; r < m; ++r) rs = std::max(rs, std::fabs(xb[r]));
    for (int c = 0; c < m; ++c) {
      column(basis[c], col);
      for (int r = 0; r < m; ++r) res[r] -= col[r] * xb[c];
    }
    for (int r = 0; r < m; ++r)
      if (std::fabs(res[r]) > 1e-11 * rs) return false;
    if (phase == 0) return true;
    duals(phase);
    double ys = 1.0;
    for (int r = 0; r < m; ++r) ys = std::max(ys, std::fabs(y[r]));
    for (int c = 0; c < m; ++c) {
      if (std::fabs(dot_column(basis[c], y.data()) - cost(basis[c], phase)) > 1e-11 * ys) return false;
    }
    return true;
  }

  // B^-1 after z's column changed from the ray ``old`` to the current one (Sherman-Morrison);
  // false if z is not basic or the new basis is near singular.
  bool move_z(const double* old) {
    int k = -1;
    for (int r = 0; r < m; ++r)
      if (basis[r] == nj) k = r;
    if (k < 0) return true;  // z nonbasic: B does not change
    double u[6];
    for (int r = 0; r < 6; ++r) u[r] = old[r] - ray[r];  // new column minus old: -(ray - old)
    double* bu = alpha.data();
    for (int r = 0; r < m; ++r) {
      double s = 0.0;
      for (int c = 0; c < 6; ++c) s += binv[r * m + c] * u[c];
      bu[r] = s;
    }
    double den = 1.0 + bu[k];
    if (!(std::fabs(den) > 1e-8)) return false;
    std::vector<double> rowk(binv.begin() + k * m, binv.begin() + (k + 1) * m);
    for (int r = 0; r < m; ++r) {
      double f = bu[r] / den;
      if (f == 0.0) continue;
      for (int c = 0; c < m; ++c) binv[r * m + c] -= f * rowk[c];
    }
    double big = 0.0;
    for (int t = 0; t < m * m; ++t) big = std::max(big, std::fabs(binv[t]));
    if (!(big < 1e10)) return false;
    for (int r = 0; r < m; ++r) {
      double s = 0.0;
      for (int c = 0; c < m; ++c) s += binv[r * m + c] * rhs[c];
      xb[r] = s;
    }
    return verify(0);
  }

  // Primal feasibility of the current basis: x_B >= 0; artificials fixed at 0 when phase 2.
  // Absolute, as HiGHS's: the LP is unit-free (columns and rays of norm about 1, rhs at most 1),
  // and a tolerance scaled by large x_B (a wedge's contact forces) would accept an artificial
  // well off zero.
  bool primal_feasible(bool fixed_art) const {
    const double tol = PRIMAL_TOL;
    for (int r = 0; r < m; ++r) {
      if (xb[r] < -tol) return false;
      if (fixed_art && is_art(basis[r]) && xb[r] > tol) return false;
    }
    return true;
  }

  double cost(int v, int phase) const {
    if (phase == 1) return is_art(v) ? -1.0 : 0.0;
    return v == nj ? zsign : 0.0;
  }
  void duals(int phase) {
    std::fill(y.begin(), y.end(), 0.0);
    for (int r = 0; r < m; ++r) {
      double c = cost(basis[r], phase);
      if (c == 0.0) continue;
      for (int k = 0; k < m; ++k) y[k] += c * binv[r * m + k];
    }
  }
  // Entering variable (largest reduced cost, or the first one under Bland's rule); -1: optimal.
  int price(int phase, bool bland) {
    duals(phase);
    // Absolute, as HiGHS's, and tighter where x_B is large: a reduced cost d moves the objective
    // by d times the step, and a wedge's contact forces (x_B ~ 1e4) made 1e-9 cost 3e-6 of z
    // (scaled by the duals instead, reduced costs of 1e-5 passed and an unbounded ray came back
    // finite). Noise then ends in the iteration cap, and HiGHS answers.
    double xs = 1.0;
    for (int r = 0; r < m; ++r) xs = std::max(xs, std::fabs(xb[r]));
    double best = DUAL_TOL / xs;
    int q = -1;
    int last = with_z && (phase == 2 || z_phase1) ? nj : nj - 1;
    for (int v = 0; v <= last; ++v) {
      if (basic[v]) continue;
      double d = cost(v, phase) - dot_column(v, y.data());
      if (d > best) {
        best = d, q = v;
        if (bland) break;
      }
    }
    entering_cost = best;
    return q;
  }
  double entering_cost = 0.0;  // the reduced cost of the last priced entering variable
  // Leaving row for entering q (alpha = B^-1 a_q); -1: unbounded.
  int ratio(int q, int phase, bool bland) {
    column(q, work.data());
    for (int r = 0; r < m; ++r) {
      double s = 0.0;
      for (int c = 0; c < m; ++c) s += binv[r * m + c] * work[c];
      alpha[r] = s;
    }
    double amax = 0.0;
    for (int r = 0; r < m; ++r) amax = std::max(amax, std::fabs(alpha[r]));
    double tol = PIVOT_TOL * std::max(1.0, amax);
    int leave = -1;
    double best = INF, best_a = 0.0;
    for (int r = 0; r < m; ++r) {
      double a = alpha[r], theta;
      if (phase == 2 && is_art(basis[r])) {  // fixed at 0: any move blocks
        if (std::fabs(a) <= tol) continue;
        theta = 0.0;
        a = std::fabs(a);
      } else {
        if (a <= tol) continue;
        theta = std::max(xb[r], 0.0) / a;
      }
      bool better = leave < 0 || theta < best - 1e-12 ||
                    (theta <= best + 1e-12 && (bland ? basis[r] < basis[leave] : a > best_a));
      if (better) leave = r, best = theta, best_a = a;
    }
    return leave;
  }
  // Basis change: q enters at row r with step theta (alpha = B^-1 a_q).
  void pivot(int r, int q, double theta) {
    double a = alpha[r];
    for (int i = 0; i < m; ++i) xb[i] -= theta * alpha[i];
    xb[r] = theta;
    double* pr = binv.data() + r * m;
    double f = 1.0 / a;
    for (int k = 0; k < m; ++k) pr[k] *= f;
    for (int i = 0; i < m; ++i) {
      if (i == r || alpha[i] == 0.0) continue;
      double g = alpha[i];
      double* pi = binv.data() + i * m;
      for (int k = 0; k < m; ++k) pi[k] -= g * pr[k];
    }
    basic[basis[r]] = 0;
    basic[q] = 1;
    basis[r] = q;
  }
  double max_weight() const {
    double w = 0.0;
    for (int r = 0; r < m; ++r)
      if (basis[r] != nj) w = std::max(w, std::fabs(xb[r]));
    return w;
  }

  double zvalue() const {
    for (int r = 0; r < m; ++r)
      if (basis[r] == nj) return std::max(xb[r], 0.0);
    return 0.0;
  }

  // Primal simplex from a primal feasible basis. phase 2 stops (REACHED) once z >= stop.
  Status run(int phase, double stop, int max_iter) {
    if (phase == 2 && stop < INF && zvalue() >= stop) return REACHED;  // the start already reaches it
    int degenerate = 0;
    bool bland = false;
    int since = 0;
    for (int it = 0; it < max_iter; ++it) {
      if (since >= REFACTOR_EVERY) {
        if (!factor()) return FAILED;
        since = 0;
      }
      int q = price(phase, bland);
      if (q < 0) {  // optimal on the updated inverse: certify on a fresh one
        if (since > 0 && !verify(phase)) {
          if (!factor()) return FAILED;
          since = 0;
          if (!primal_feasible(phase == 2)) return FAILED;
          if (price(phase, bland) >= 0) continue;
        }
        return OPTIMAL;
      }
      int r = ratio(q, phase, bland);
      if (r < 0) {
        // Unbounded only along a real improvement; a reduced cost below HiGHS's tolerance
        // (admitted by the tighter one above) with no blocking row is rounding: optimal.
        if (entering_cost <= DUAL_TOL) return since > 0 && !verify(phase) ? FAILED : OPTIMAL;
        return phase == 2 ? UNBOUNDED : FAILED;
      }
      // A fixed artificial leaves at zero (its row blocks any move); others at the ratio.
      double theta = phase == 2 && is_art(basis[r]) ? 0.0 : std::max(xb[r], 0.0) / alpha[r];
      degenerate = theta <= 1e-12 ? degenerate + 1 : 0;
      if (degenerate > 2 * m) bland = true;  // anti-cycling
      pivot(r, q, theta);
      ++since;
      ++iterations;
      if (phase == 2 && stop < INF && zvalue() >= stop) {
        if (!verify(0) && !factor()) return FAILED;
        if (!primal_feasible(true)) return FAILED;
        if (zvalue() >= stop) return REACHED;
        since = 0;
      }
    }
    return FAILED;
  }

  // Phase 1 from the artificial basis: OPTIMAL (feasible; artificials driven out where possible)
  // or INFEASIBLE (y then holds a Farkas ray). z stays at 0 (the equilibrium's LP) unless
  // ``free_z``: then any z >= 0 is feasible (whether the ray meets the piece at all).
  Status phase1(int max_iter, bool free_z = false) {
    std::vector<int> vars(m);
    for (int r = 0; r < m; ++r) vars[r] = nj + 1 + r;
    bool z = with_z;
    with_z = free_z && z;
    z_phase1 = with_z;
    if (!load(vars)) return with_z = z, z_phase1 = false, FAILED;
    Status s = run(1, INF, max_iter);
    with_z = z;
    z_phase1 = false;
    if (s != OPTIMAL) return FAILED;
    double infeas = 0.0;
    for (int r = 0; r < m; ++r)
      if (is_art(basis[r])) infeas += std::max(xb[r], 0.0);
    if (infeas > FEASIBLE_TOL) {
      duals(1);  // y^T a_k >= 0 on the piece, y^T rhs = -infeasibility < 0
      return INFEASIBLE;
    }
    // Drive basic artificials (at zero) out where a structural column (or a free z) can replace them.
    const int last = free_z && with_z ? nj : nj - 1;
    for (int r = 0; r < m; ++r) {
      if (!is_art(basis[r])) continue;
      double best = 1e-7;
      int q = -1;
      for (int v = 0; v <= last; ++v) {
        if (basic[v]) continue;
        double a = dot_column(v, binv.data() + r * m);
        if (std::fabs(a) > best) best = std::fabs(a), q = v;
      }
      if (q >= 0) {
        basic[basis[r]] = 0, basic[q] = 1, basis[r] = q;
        if (!factor()) return FAILED;
      }
    }
    if (!factor()) return FAILED;
    return primal_feasible(true) ? OPTIMAL : FAILED;
  }
};

}  // namespace
