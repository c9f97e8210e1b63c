// The compiled kernel of the fast path: a whole evaluation of z = min_i max_j z_ij in one call.
//
// Every LP of Eq. (12) is small (m = 6 + r rows, the columns of one piece), so a dense revised
// simplex with an explicit basis inverse solves it in microseconds; the cost of the measure is
// then the number of LPs, which the search keeps low:
//  - admissibility of a piece is certified by a basis of the z = 0 LP (x_B = B^-1 rhs >= 0) or
//    refuted by a Farkas ray (y^T a_k >= 0 on the piece, y^T rhs < 0); both are shared between
//    pieces (pieces share most of their contacts) and kept between evaluations;
//  - each ray LP warm-starts from the optimal basis of the same (direction, piece) last time, or
//    of the same piece under another direction, or from its equilibrium basis;
//  - a direction is closed as soon as one piece reaches the running minimum U (its LP stops
//    there), and a piece is skipped when an inequality of its cone (an LP dual) bounds it below
//    the direction's best.
// Every answer is certified on a fresh factorization (primal and dual feasibility); what the
// simplex cannot settle goes to the caller's HiGHS fallback.
//
// Conventions: A is passed transposed, (n, m) row-major, so a column is contiguous. Variables of
// one piece's LP: local structural columns 0..nj-1, then z (nj), then one artificial per row
// (nj + 1 + r). Bases are stored in union terms: a column index >= 0, Z_CODE for z, ART(r).

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

namespace py = pybind11;

namespace {

constexpr double INF = std::numeric_limits<double>::infinity();
constexpr int EMPTY = INT_MIN;
constexpr int Z_CODE = -1;
inline int art_code(int r) { return -2 - r; }
inline bool is_art_code(int c) { return c <= -2 && c != EMPTY; }
inline int art_row(int c) { return -2 - c; }

// Tolerances of the unit-free LPs, HiGHS's (1e-9) in the other paths.
constexpr double PRIMAL_TOL = 1e-9;
constexpr double DUAL_TOL = 1e-9;
constexpr double PIVOT_TOL = 1e-9;
constexpr double SINGULAR_TOL = 1e-11;
constexpr double FEASIBLE_TOL = 1e-9;  // largest sum of artificials of a feasible equilibrium LP
constexpr double FARKAS_TOL = 1e-7;    // y^T rhs below -this (relative) refutes
constexpr int REFACTOR_EVERY = 24;
// Largest contact weight of a basis the kernel answers for. The LPs are unit-free (rhs <= 1,
// unit columns and rays), so weights beyond this mean nearly parallel columns (a shallow wedge):
// there a tolerance of 1e-9 on x_B moves z by 1e-5, and HiGHS (with its own scaling) decides.
constexpr double MAX_WEIGHT = 1e3;
constexpr int FACETS = 16;       // valid inequalities kept per piece
constexpr int SHARED_RAYS = 32;  // Farkas rays kept for all pieces
constexpr int SHARED_BASES = 8;  // feasible equilibrium bases kept for all pieces
constexpr int POOL = 64;         // optimal duals of one direction tried on its other pieces
constexpr int LOWER = 8;         // inequalities kept per piece from its entry LPs
// Two intervals of a ray chain when the entry of one is within this (relative, in the LP's units)
// of the reach of the other: the LPs settle each end to about 1e-9.
constexpr double CHAIN_TOL = 1e-8;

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

struct Piece {
  std::vector<int> eq;           // equilibrium basis (union codes), empty: none
  std::vector<double> eq_inv;    // its inverse, valid while version == eq_version
  long eq_version = -1;
  std::vector<int> last;         // latest optimal ray basis
  std::vector<double> last_inv;  // its inverse under the ray of direction last_dir
  int last_dir = -1;
  long last_version = -1;
  std::vector<int> rays;         // D x m ray bases, lazily sized
  std::vector<double> facets;    // FACETS x m
  int n_facets = 0;
  int farkas = -1;               // index into the shared rays that refuted it last time
  std::vector<int> entries;      // D x m bases of the entry LPs (min z), lazily sized
  std::vector<double> lower;     // LOWER x m valid inequalities from entry LPs and their Farkas rays
  int n_lower = 0;
};

// The basis of one direction's best piece with its inverse, while A and the rays stay: if it
// was optimal it stays dual feasible, so a new rhs is certified by x_B = B^-1 rhs >= 0 alone; if
// it only reached the bound U, it still closes the direction when primal feasible with z >= U.
struct Winner {
  int piece = -1;
  long version = -1;
  bool optimal = false;
  std::vector<int> codes;
  std::vector<double> binv;
  double z = -INF;  // this evaluation's value (-inf: not yet)
};

struct Farkas {
  std::vector<double> y;  // (m)
  std::vector<double> g;  // y^T A over the union columns (n)
  double yr = 0.0;        // y^T rhs of this evaluation
};

class Kernel {
 public:
  // Pieces as contact points (members (P, w)); point p owns the union columns point_starts[p] ..
  // point_starts[p + 1] - 1, so a piece's columns are its members' ranges side by side.
  Kernel(int m, py::array_t<int, py::array::c_style | py::array::forcecast> members,
         py::array_t<int, py::array::c_style | py::array::forcecast> point_starts, int n_dir)
      : m_(m), n_dir_(n_dir) {
    // Checked here, though the Python side builds them right: cheap next to one LP, and a bad
    // value would read out of bounds.
    if (m < 6 || m > 4096)
      throw std::invalid_argument("kernel: m must be 6 to 4096 (6 + torque rows), got " + std::to_string(m));
    if (n_dir < 1) throw std::invalid_argument("kernel: n_dir must be positive, got " + std::to_string(n_dir));
    if (members.ndim() != 2 || point_starts.ndim() != 1 || point_starts.size() < 1)
      throw std::invalid_argument("kernel: members or point_starts of the wrong shape");
    const int* starts = point_starts.data();
    if (starts[0] != 0) throw std::invalid_argument("kernel: point_starts must start at 0");
    for (py::ssize_t q = 1; q < point_starts.size(); ++q)
      if (starts[q] < starts[q - 1]) throw std::invalid_argument("kernel: point_starts must be non-decreasing");
    width_ = static_cast<int>(members.shape(1));
    n_pieces_ = static_cast<int>(members.shape(0));
    members_.assign(members.data(), members.data() + members.size());
    point_starts_.assign(point_starts.data(), point_starts.data() + point_starts.size());
    n_ = point_starts_.back();
    const int n_points = static_cast<int>(point_starts_.size()) - 1;
    offsets_.assign(1, 0);
    for (int j = 0; j < n_pieces_; ++j) {
      for (int t = 0; t < width_; ++t) {
        int q = members_[static_cast<size_t>(j) * width_ + t];
        if (q < 0 || q >= n_points) throw std::invalid_argument("kernel: a member out of range");
        for (int k = point_starts_[q]; k < point_starts_[q + 1]; ++k) cols_.push_back(k);
      }
      offsets_.push_back(static_cast<int>(cols_.size()));
    }
    pieces_.resize(n_pieces_);
    winner_.assign(n_dir_, -1);
    winners_.resize(n_dir_);
    rank_.resize(n_dir_);
    std::iota(rank_.begin(), rank_.end(), 0);
    keep_inverses_ = static_cast<double>(n_pieces_) * m_ * m_ <= 4e6;
    local_.assign(n_, -1);
    stamp_.assign(n_, -1);
  }

  int max_iterations = -1;  // < 0: 50 (m + nj); 0 forces every LP to the fallback (tests)

  py::array_t<int> piece_columns(int j) const {
    if (j < 0 || j >= n_pieces_) throw std::out_of_range("kernel: no such piece");
    py::array_t<int> out(offsets_[j + 1] - offsets_[j]);
    std::copy(cols_.begin() + offsets_[j], cols_.begin() + offsets_[j + 1], out.mutable_data());
    return out;
  }

  py::tuple evaluate(py::array_t<double, py::array::c_style | py::array::forcecast> at,
                     py::array_t<double, py::array::c_style | py::array::forcecast> rhs,
                     py::array_t<double, py::array::c_style | py::array::forcecast> rays,
                     py::array_t<double, py::array::c_style | py::array::forcecast> factors, double threshold,
                     bool per_direction, bool chain, py::object fallback, py::object progress) {
    load(at, rhs, rays, factors, fallback, progress);
    std::vector<int> admissible = admissibility();
    set_others(admissible, chain);
    py::array_t<double> values(n_dir_);
    py::array_t<bool> exact(n_dir_);
    int meets = -1;
    std::fill(values.mutable_data(), values.mutable_data() + n_dir_, std::numeric_limits<double>::quiet_NaN());
    std::fill(exact.mutable_data(), exact.mutable_data() + n_dir_, false);
    if (!admissible.empty()) meets = search(admissible, threshold, per_direction, values.mutable_data(), exact.mutable_data());
    py::array_t<int> adm(static_cast<py::ssize_t>(admissible.size()));
    std::copy(admissible.begin(), admissible.end(), adm.mutable_data());
    py::dict stats;
    stats["lp_solves"] = solves_, stats["equilibrium_lps"] = eq_lps_, stats["ray_lps"] = solves_ - eq_lps_;
    stats["certified_rays"] = certified_, stats["shared_certificates"] = shared_certificates_;
    stats["iterations"] = iterations_, stats["fallbacks"] = fallbacks_, stats["bounded_by_duals"] = covered_;
    stats["chain_lps"] = chain_lps_;
    return py::make_tuple(adm, values, exact, meets, stats);
  }

  // The interval [a_ij, b_ij] (LP units times c_i; nan, nan where the ray misses the piece) of
  // each piece in ``pieces`` for every direction, as two (len(pieces), n_dir) arrays: what the
  // stability radius needs (each piece's values, not only the best). ``held`` flags the pieces
  // that hold the equilibrium for this rhs (evaluate finds them: their a_ij is 0 and b_ij is the
  // ray LP's); warm starts and certificates are those of evaluate.
  py::tuple intervals(py::array_t<double, py::array::c_style | py::array::forcecast> at,
                      py::array_t<double, py::array::c_style | py::array::forcecast> rhs,
                      py::array_t<double, py::array::c_style | py::array::forcecast> rays,
                      py::array_t<double, py::array::c_style | py::array::forcecast> factors,
                      py::array_t<int, py::array::c_style | py::array::forcecast> pieces,
                      py::array_t<bool, py::array::c_style | py::array::forcecast> held, py::object fallback) {
    load(at, rhs, rays, factors, fallback, py::none());
    const int count = static_cast<int>(pieces.size());
    if (held.size() != count) throw std::invalid_argument("kernel: pieces and held of different lengths");
    const int* idx = pieces.data();
    const bool* h = held.data();
    for (int t = 0; t < count; ++t)
      if (idx[t] < 0 || idx[t] >= n_pieces_) throw std::out_of_range("kernel: no such piece");
    const double nan = std::numeric_limits<double>::quiet_NaN();
    py::array_t<double> lo(std::vector<py::ssize_t>{count, n_dir_}), hi(std::vector<py::ssize_t>{count, n_dir_});
    double* a = lo.mutable_data();
    double* b = hi.mutable_data();
    for (int t = 0; t < count; ++t) {
      for (int i = 0; i < n_dir_; ++i) {
        const size_t k = static_cast<size_t>(t) * n_dir_ + i;
        bool reached;
        if (h[t]) {
          a[k] = 0.0, b[k] = ray(i, idx[t], INF, reached);
        } else if (entry(i, idx[t], a[k])) {
          b[k] = exit(i, idx[t], INF, reached);
        } else {
          a[k] = b[k] = nan;
        }
      }
    }
    return py::make_tuple(lo, hi);
  }

 private:
  // The inputs of one call; a new A or new rays invalidate the kept inverses (version_).
  void load(const py::array_t<double, py::array::c_style | py::array::forcecast>& at,
            const py::array_t<double, py::array::c_style | py::array::forcecast>& rhs,
            const py::array_t<double, py::array::c_style | py::array::forcecast>& rays,
            const py::array_t<double, py::array::c_style | py::array::forcecast>& factors, py::object fallback,
            py::object progress) {
    if (at.ndim() != 2 || at.shape(0) != n_ || at.shape(1) != m_ || rhs.size() != m_ || rays.ndim() != 2 ||
        rays.shape(0) != n_dir_ || rays.shape(1) != 6 || factors.size() != n_dir_)
      throw std::invalid_argument("kernel: arrays of the wrong shape");
    const double* a = at.data();
    const size_t na = static_cast<size_t>(n_) * m_;
    for (py::ssize_t k = 0; k < rhs.size(); ++k)
      if (!std::isfinite(rhs.data()[k])) throw std::invalid_argument("kernel: rhs must be finite");
    for (py::ssize_t k = 0; k < rays.size(); ++k)
      if (!std::isfinite(rays.data()[k])) throw std::invalid_argument("kernel: rays must be finite");
    for (py::ssize_t k = 0; k < factors.size(); ++k)
      if (!(factors.data()[k] > 0.0) || !std::isfinite(factors.data()[k]))
        throw std::invalid_argument("kernel: factors must be positive and finite");
    if (a_.size() != na || std::memcmp(a_.data(), a, sizeof(double) * na) != 0) {
      // Checked as it arrives (the kept one was): most calls bring the same matrix.
      for (size_t k = 0; k < na; ++k)
        if (!std::isfinite(a[k])) throw std::invalid_argument("kernel: at must be finite");
      a_.assign(a, a + na);
      for (auto& p : pieces_) p.n_facets = p.n_lower = 0;  // inequalities of the old cones
      for (auto& f : shared_) recompute_g(f);
      ++version_;
    }
    if (rays_.size() != static_cast<size_t>(6 * n_dir_) ||
        std::memcmp(rays_.data(), rays.data(), sizeof(double) * 6 * n_dir_) != 0)
      ++version_;
    for (auto& w : winners_) w.z = -INF;
    rhs_.assign(rhs.data(), rhs.data() + m_);
    rhs_scale_ = 1.0;
    for (double v : rhs_) rhs_scale_ = std::max(rhs_scale_, std::fabs(v));
    rays_.assign(rays.data(), rays.data() + 6 * n_dir_);
    factors_.assign(factors.data(), factors.data() + n_dir_);
    fallback_ = fallback;
    progress_ = progress;
    solves_ = fallbacks_ = certified_ = eq_lps_ = shared_certificates_ = covered_ = chain_lps_ = 0;
    iterations_ = 0;
    for (auto& f : shared_) {
      f.yr = 0.0;
      for (int r = 0; r < m_; ++r) f.yr += f.y[r] * rhs_[r];
    }
  }

  int m_, n_, n_dir_, n_pieces_, width_ = 0;
  std::vector<int> offsets_, cols_, members_, point_starts_;
  // This direction's optimal duals so far, as each point's smallest y^T a_k (K x points): one
  // valid on piece j bounds z_ij by the value of the piece it came from (<= the best).
  std::vector<double> pool_;
  int pool_size_ = 0;
  std::vector<double> last_y_;
  bool last_has_y_ = false;
  std::vector<Piece> pieces_;
  std::vector<double> a_, rhs_, rays_, factors_;
  double rhs_scale_ = 1.0;
  std::vector<Farkas> shared_;
  std::vector<std::vector<int>> feasible_;  // recent equilibrium bases feasible for this rhs
  std::vector<int> winner_, rank_;
  std::vector<Winner> winners_;
  long version_ = 0;
  bool keep_inverses_ = true;  // per-piece inverses, unless they would take too much memory
  std::vector<int> vars_, first_;
  std::vector<std::pair<double, int>> rest_;
  int latest_ = -1;
  std::vector<int> local_, stamp_;
  int stamp_id_ = 0, marked_ = -1;
  Simplex lp_;
  py::object fallback_, progress_;
  long solves_ = 0, fallbacks_ = 0, iterations_ = 0, certified_ = 0, eq_lps_ = 0, shared_certificates_ = 0;
  long covered_ = 0, chain_lps_ = 0;
  // The union's chain along a ray: the pieces that do not hold the equilibrium (empty unless
  // chaining), and per piece this direction's state (0 untried, 1 entry known, 2 settled).
  std::vector<int> others_;
  std::vector<char> chain_state_;
  std::vector<double> entry_at_;
  std::vector<int> chain_first_;  // per direction: the piece that extended its chain last time

  int nj(int j) const { return offsets_[j + 1] - offsets_[j]; }
  const int* cols(int j) const { return cols_.data() + offsets_[j]; }
  int iter_cap(int j) const { return max_iterations >= 0 ? max_iterations : 50 * (m_ + nj(j)) + 100; }

  void recompute_g(Farkas& f) {
    f.g.assign(n_, 0.0);
    for (int k = 0; k < n_; ++k) {
      double s = 0.0;
      for (int r = 0; r < m_; ++r) s += f.y[r] * a_[static_cast<size_t>(k) * m_ + r];
      f.g[k] = s;
    }
  }

  // Map union columns of piece j to local indices (stamp_ marks membership).
  void mark(int j) {
    if (marked_ == j) return;  // still the marked piece: the map holds
    marked_ = j;
    ++stamp_id_;
    const int* c = cols(j);
    for (int v = 0; v < nj(j); ++v) stamp_[c[v]] = stamp_id_, local_[c[v]] = v;
  }
  // Union codes -> local variables of the marked piece j; false if a column is not in it.
  bool to_local(int j, const std::vector<int>& codes, std::vector<int>& vars) const {
    return static_cast<int>(codes.size()) == m_ && to_local(j, codes.data(), vars);
  }
  bool to_local(int j, const int* codes, std::vector<int>& vars) const {
    vars.resize(m_);
    for (int r = 0; r < m_; ++r) {
      int c = codes[r];
      if (c >= 0) {
        if (stamp_[c] != stamp_id_) return false;
        vars[r] = local_[c];
      } else if (c == Z_CODE) {
        vars[r] = nj(j);
      } else if (is_art_code(c)) {
        vars[r] = nj(j) + 1 + art_row(c);
      } else {
        return false;
      }
    }
    return true;
  }
  void to_codes(int j, int* out) const {
    const int* c = cols(j);
    for (int r = 0; r < m_; ++r) {
      int v = lp_.basis[r];
      out[r] = v < lp_.nj ? c[v] : (v == lp_.nj ? Z_CODE : art_code(v - lp_.nj - 1));
    }
  }
  void setup(int j, int dir) {
    lp_.reset(m_, nj(j), a_.data(), rhs_.data(), cols(j));
    lp_.with_z = dir >= 0;
    if (dir >= 0)
      for (int r = 0; r < 6; ++r) lp_.ray[r] = rays_[6 * dir + r];
  }

  bool refuted_by(const Farkas& f, int j) const {
    if (!(f.yr < -FARKAS_TOL)) return false;  // rays are scaled to a largest entry 1
    double tol = -DUAL_TOL;
    const int* c = cols(j);
    for (int v = 0; v < nj(j); ++v)
      if (f.g[c[v]] < tol) return false;
    return true;
  }

  // -- admissibility -----------------------------------------------------------------------

  // Whether the equilibrium basis ``codes`` is feasible for piece j; it becomes j's own (with
  // its inverse kept while A stays) when it is.
  bool try_eq_basis(int j, const std::vector<int>& codes, std::vector<int>& vars) {
    if (codes.empty() || !to_local(j, codes, vars)) return false;
    Piece& p = pieces_[j];
    if (&codes == &p.eq && p.eq_version == version_) {  // its kept inverse
      if (!lp_.load(vars, false)) return false;
      lp_.set_inverse(p.eq_inv.data());
    } else if (!lp_.load(vars)) {
      return false;
    }
    if (!lp_.primal_feasible(true) || lp_.max_weight() > MAX_WEIGHT) return false;
    keep_eq(p, codes);
    return true;
  }
  void keep_eq(Piece& p, const std::vector<int>& codes) {
    if (&codes != &p.eq) p.eq = codes;
    if (keep_inverses_ && p.eq_version != version_) {
      p.eq_inv.assign(lp_.binv.begin(), lp_.binv.end());
      p.eq_version = version_;
    }
  }

  std::vector<int> admissibility() {
    feasible_.clear();
    std::vector<int> out, vars;
    for (int j = 0; j < n_pieces_; ++j) {
      if (progress_ && !progress_.is_none() && (j & 255) == 255) progress_(256);
      Piece& p = pieces_[j];
      setup(j, -1);
      mark(j);
      if (try_eq_basis(j, p.eq, vars)) {
        remember_feasible(p.eq);
        out.push_back(j);
        continue;
      }
      if (p.farkas >= 0 && p.farkas < static_cast<int>(shared_.size()) && refuted_by(shared_[p.farkas], j)) continue;
      bool settled = false;
      for (size_t b = feasible_.size(); b-- > 0 && !settled;) {
        p.eq_version = -1;  // another basis: its inverse is not p.eq_inv
        if (try_eq_basis(j, feasible_[b], vars)) settled = true;
      }
      if (settled) {
        ++shared_certificates_;
        out.push_back(j);
        continue;
      }
      for (size_t f = shared_.size(); f-- > 0 && !settled;) {  // the latest first
        if (refuted_by(shared_[f], j)) p.farkas = static_cast<int>(f), settled = true;
      }
      if (settled) {
        ++shared_certificates_;
        continue;
      }
      if (equilibrium_lp(j)) out.push_back(j);
    }
    return out;
  }

  void remember_feasible(const std::vector<int>& codes) {
    for (const auto& b : feasible_)
      if (b == codes) return;
    if (feasible_.size() >= SHARED_BASES) feasible_.erase(feasible_.begin());
    feasible_.push_back(codes);
  }

  bool equilibrium_lp(int j) {
    Piece& p = pieces_[j];
    ++solves_, ++eq_lps_;
    Status s = lp_.phase1(iter_cap(j));
    iterations_ += lp_.iterations;
    s = weighed(s);
    if (s == OPTIMAL) {
      p.eq.resize(m_);
      to_codes(j, p.eq.data());
      p.eq_version = -1;
      keep_eq(p, p.eq);
      remember_feasible(p.eq);
      return true;
    }
    if (s == INFEASIBLE) {
      Farkas f;
      f.y = lp_.y;
      double size = 0.0;
      for (double v : f.y) size = std::max(size, std::fabs(v));
      if (size > 0.0) {
        for (double& v : f.y) v /= size;
        recompute_g(f);
        f.yr = 0.0;
        for (int r = 0; r < m_; ++r) f.yr += f.y[r] * rhs_[r];
        if (refuted_by(f, j)) {
          if (shared_.size() >= SHARED_RAYS) {
            shared_.erase(shared_.begin());
            for (auto& q : pieces_) q.farkas = -1;  // the indices moved
          }
          shared_.push_back(std::move(f));
          p.farkas = static_cast<int>(shared_.size()) - 1;
        }
      }
      p.eq.clear();
      return false;
    }
    ++fallbacks_;
    p.eq.clear();
    return py::cast<bool>(fallback_(0, j, -1));
  }

  // -- rays --------------------------------------------------------------------------------

  // The basis slot of direction i in ``slots`` (D x m, sized on first use).
  int* slot_of(std::vector<int>& slots, int i) {
    if (slots.empty()) slots.assign(static_cast<size_t>(n_dir_) * m_, EMPTY);
    return slots.data() + static_cast<size_t>(i) * m_;
  }
  // A settled basis whose contact weights exceed MAX_WEIGHT is not certified: HiGHS decides.
  Status weighed(Status s) const {
    return (s == OPTIMAL || s == REACHED) && lp_.max_weight() > MAX_WEIGHT ? FAILED : s;
  }

  // z_ij in the LP's units (times c_i: comparable across directions); stops at ``stop``.
  // reached: the LP stopped at the bound (a lower bound, not the value).
  double ray(int i, int j, double stop, bool& reached) {
    Piece& p = pieces_[j];
    reached = false;
    last_has_y_ = false;
    setup(j, i);
    mark(j);
    const double c = factors_[i];
    const double lp_stop = stop < INF ? stop / c : INF;
    int* slot = slot_of(p.rays, i);
    std::vector<int>& vars = vars_;
    Winner& w = winners_[i];
    if (w.piece == j && w.version == version_ && to_local(j, w.codes, vars) && lp_.load(vars, false)) {
      lp_.set_inverse(w.binv.data());
      if (lp_.primal_feasible(true) && lp_.max_weight() <= MAX_WEIGHT) {
        double z = lp_.zvalue() * c;
        if (w.optimal || z >= stop) {
          ++certified_;
          w.z = std::max(w.z, z);
          reached = !w.optimal;
          if (w.optimal) {
            lp_.duals(2);
            last_y_ = lp_.y, last_has_y_ = true;
          }
          return z;
        }
      }
    }
    // Warm starts: the piece's latest optimal basis when it was this direction's (its inverse
    // kept); this pair's basis last time; the piece's latest optimal basis with z's column moved
    // to this ray (a rank-one update of its kept inverse); its equilibrium basis.
    const bool own_last = p.last_dir == i && p.last_version == version_ && !p.last.empty();
    bool started = own_last && to_local(j, p.last, vars) && lp_.load(vars, false) &&
                   (lp_.set_inverse(p.last_inv.data()), lp_.primal_feasible(true));
    if (!started)
      started = slot[0] != EMPTY && to_local(j, slot, vars) && lp_.load(vars) && lp_.primal_feasible(true);
    if (!started && !own_last && !p.last.empty() && to_local(j, p.last, vars)) {
      if (p.last_version == version_ && lp_.load(vars, false)) {
        lp_.set_inverse(p.last_inv.data());
        started = lp_.move_z(rays_.data() + 6 * p.last_dir) && lp_.primal_feasible(true);
      } else {
        started = lp_.load(vars) && lp_.primal_feasible(true);
      }
    }
    if (!started && !p.eq.empty() && to_local(j, p.eq, vars)) {
      if (p.eq_version == version_ && lp_.load(vars, false)) {
        lp_.set_inverse(p.eq_inv.data());
        started = lp_.primal_feasible(true);
      } else {
        started = lp_.load(vars) && lp_.primal_feasible(true);
      }
    }
    ++solves_;
    lp_.iterations = 0;
    Status s = FAILED;
    if (started) {
      s = lp_.run(2, lp_stop, iter_cap(j));
    } else if (lp_.phase1(iter_cap(j)) == OPTIMAL) {
      s = lp_.run(2, lp_stop, iter_cap(j));
    }
    iterations_ += lp_.iterations;
    s = weighed(s);
    if (s == OPTIMAL || s == REACHED) {
      to_codes(j, slot);
      double z = lp_.zvalue() * c;
      if (s == OPTIMAL) {
        p.last.assign(slot, slot + m_);
        if (keep_inverses_) {
          p.last_inv.assign(lp_.binv.begin(), lp_.binv.end());
          p.last_dir = i, p.last_version = version_;
        }
        add_facet(p);  // leaves the duals in lp_.y
        last_y_ = lp_.y, last_has_y_ = true;
      }
      if (z >= w.z) {  // this direction's best piece so far: keep its inverse
        w.piece = j, w.version = version_, w.z = z, w.optimal = s == OPTIMAL;
        w.codes.assign(slot, slot + m_);
        w.binv.assign(lp_.binv.begin(), lp_.binv.end());
      }
      reached = s == REACHED;
      return z;
    }
    if (s == UNBOUNDED) return INF;
    ++fallbacks_;
    return py::cast<double>(fallback_(1, j, i)) * c;
  }

  // The optimal LP dual y (y^T a_k >= 0 on the piece): z_i'j <= y^T rhs / (y^T w_i') for every i'.
  void add_facet(Piece& p) { keep_dual(p.facets, p.n_facets, FACETS, 2); }

  // The current basis's duals of ``phase``, scaled to a largest entry 1, into the ring ``ring``
  // of ``slots`` inequalities (``count`` kept so far); leaves the duals in lp_.y.
  void keep_dual(std::vector<double>& ring, int& count, int slots, int phase) {
    lp_.duals(phase);
    if (ring.empty()) ring.assign(static_cast<size_t>(slots) * m_, 0.0);
    double size = 0.0;
    for (double v : lp_.y) size = std::max(size, std::fabs(v));
    if (!(size > 0.0)) return;
    double* dst = ring.data() + static_cast<size_t>(count % slots) * m_;
    for (int r = 0; r < m_; ++r) dst[r] = lp_.y[r] / size;
    ++count;
  }

  // Upper bound on z_ij (times c_i) from the piece's inequalities; inf if none applies.
  double upper_bound(int i, int j) const {
    const Piece& p = pieces_[j];
    const int k = std::min(p.n_facets, FACETS);
    const double* ray = rays_.data() + 6 * i;
    double best = INF;
    for (int f = 0; f < k; ++f) {
      const double* y = p.facets.data() + static_cast<size_t>(f) * m_;
      double rate = 0.0, reach = 0.0;
      for (int r = 0; r < 6; ++r) rate -= y[r] * ray[r];  // y^T w_i, w_i = -[ray; 0]
      if (!(rate > 1e-12)) continue;
      for (int r = 0; r < m_; ++r) reach += y[r] * rhs_[r];
      best = std::min(best, std::max(reach, 0.0) / rate);
    }
    return best * factors_[i];
  }

  void pool_add() {
    if (!last_has_y_ || width_ == 0) return;
    const int n_points = static_cast<int>(point_starts_.size()) - 1;
    double size = 0.0;
    for (double v : last_y_) size = std::max(size, std::fabs(v));
    if (!(size > 0.0)) return;
    const int slot = pool_size_ % POOL;
    if (pool_.size() < static_cast<size_t>(POOL) * n_points) pool_.resize(static_cast<size_t>(POOL) * n_points);
    double* pmin = pool_.data() + static_cast<size_t>(slot) * n_points;
    for (int q = 0; q < n_points; ++q) {
      double lo = INF;
      for (int k = point_starts_[q]; k < point_starts_[q + 1]; ++k) {
        const double* a = a_.data() + static_cast<size_t>(k) * m_;
        double s = 0.0;
        for (int r = 0; r < m_; ++r) s += last_y_[r] * a[r];
        lo = std::min(lo, s / size);
      }
      pmin[q] = lo;
    }
    ++pool_size_;
  }
  // Whether a pooled dual is valid on piece j (then z_ij <= the best of this direction).
  bool covered(int j) const {
    const int n_points = static_cast<int>(point_starts_.size()) - 1;
    const int k = std::min(pool_size_, POOL);
    const int* mem = members_.data() + static_cast<size_t>(j) * width_;
    for (int f = 0; f < k; ++f) {
      const double* pmin = pool_.data() + static_cast<size_t>(f) * n_points;
      bool valid = true;
      for (int t = 0; t < width_ && valid; ++t) valid = pmin[mem[t]] >= -DUAL_TOL;
      if (valid) return true;
    }
    return false;
  }

  // z_i = max_j z_ij, or a lower bound >= U once one piece reaches U: (value, exact).
  std::pair<double, bool> direction_value(int i, const std::vector<int>& admissible, double U) {
    double best = -INF;
    int arg = -1;
    bool exact = true;
    // The last winner of this direction first, then the latest winner, then by decreasing bound.
    std::vector<int>& first = first_;
    first.clear();
    pool_size_ = 0;
    auto usable = [&](int j) { return j >= 0 && std::binary_search(admissible.begin(), admissible.end(), j); };
    if (usable(winner_[i])) first.push_back(winner_[i]);
    if (usable(latest_) && latest_ != winner_[i]) first.push_back(latest_);
    for (int j : first) {
      bool reached;
      double z = ray(i, j, U, reached);
      if (z > best) best = z, arg = j;
      if (reached || best >= U) {
        winner_[i] = arg;
        return {best, std::isinf(best)};
      }
      pool_add();
    }
    std::vector<std::pair<double, int>>& rest = rest_;
    rest.clear();
    for (int j : admissible) {
      if (std::find(first.begin(), first.end(), j) != first.end()) continue;
      rest.emplace_back(upper_bound(i, j), j);
    }
    std::sort(rest.begin(), rest.end(), [](const auto& x, const auto& y) { return x.first > y.first; });
    for (const auto& [ub, j] : rest) {
      if (ub <= best) break;  // sorted: no other piece can beat the best
      if (covered(j)) {
        ++covered_;
        continue;
      }
      bool reached;
      double z = ray(i, j, U, reached);
      if (z > best) best = z, arg = j;
      if (reached || best >= U) {
        exact = std::isinf(best);
        break;
      }
      pool_add();
    }
    if (arg >= 0) winner_[i] = arg;
    if (best == -INF) best = 0.0;  // every piece bounded by 0
    return {best, exact};
  }


  // -- the union's chain along a ray ------------------------------------------------------

  void set_others(const std::vector<int>& admissible, bool chain) {
    others_.clear();
    if (!chain) return;
    for (int j = 0, k = 0; j < n_pieces_; ++j) {
      if (k < static_cast<int>(admissible.size()) && admissible[k] == j) {
        ++k;
        continue;
      }
      others_.push_back(j);
    }
    chain_state_.assign(n_pieces_, 0);
    entry_at_.assign(n_pieces_, INF);
    if (chain_first_.size() != static_cast<size_t>(n_dir_)) chain_first_.assign(n_dir_, -1);
  }

  // Bounds [lo, hi] (times c_i) on the interval of piece j along ray i from its kept inequalities
  // y (y^T a_k >= 0 on the piece: y^T rhs + t y^T ray >= 0 for every t the ray spends in it); hi
  // below lo: the ray misses it.
  void chain_bounds(int i, int j, double& lo, double& hi) const {
    const Piece& p = pieces_[j];
    const double* ray = rays_.data() + 6 * i;
    lo = 0.0, hi = INF;
    auto apply = [&](const double* y) {
      double rate = 0.0, reach = 0.0;
      for (int r = 0; r < 6; ++r) rate -= y[r] * ray[r];
      for (int r = 0; r < m_; ++r) reach += y[r] * rhs_[r];
      if (rate > 1e-12) {
        hi = std::min(hi, reach / rate);
      } else if (rate < -1e-12) {
        lo = std::max(lo, reach / rate);
      } else if (reach < -1e-9) {
        hi = -INF;
      }
    };
    for (int f = 0; f < std::min(p.n_facets, FACETS); ++f) apply(p.facets.data() + static_cast<size_t>(f) * m_);
    for (int f = 0; f < std::min(p.n_lower, LOWER); ++f) apply(p.lower.data() + static_cast<size_t>(f) * m_);
    if (p.farkas >= 0 && p.farkas < static_cast<int>(shared_.size()) && refuted_by(shared_[p.farkas], j))
      apply(shared_[p.farkas].y.data());
    lo *= factors_[i], hi *= factors_[i];
  }

  // An entry LP's optimal duals (phase 2) or its Farkas ray (phase 1): valid on the piece under every ray.
  void add_lower(Piece& p, int phase) { keep_dual(p.lower, p.n_lower, LOWER, phase); }

  // Loads the basis ``codes`` (union codes) of the marked piece j; whether it is primal feasible.
  bool start_at(int j, const int* codes) {
    std::vector<int>& vars = vars_;
    return codes[0] != EMPTY && to_local(j, codes, vars) && lp_.load(vars) && lp_.primal_feasible(true);
  }

  // a_ij (times c_i), the smallest t >= 0 with t l_i in piece j; false when the ray misses it.
  bool entry(int i, int j, double& a) {
    Piece& p = pieces_[j];
    setup(j, i);
    mark(j);
    lp_.zsign = -1.0;
    const double c = factors_[i];
    int* slot = slot_of(p.entries, i);
    bool started = start_at(j, slot) || start_at(j, slot_of(p.rays, i));
    ++solves_, ++chain_lps_;
    lp_.iterations = 0;
    Status s = FAILED;
    if (started) {
      s = lp_.run(2, INF, iter_cap(j));
    } else {
      Status f = lp_.phase1(iter_cap(j), true);
      if (f == INFEASIBLE) {  // y^T a >= 0 on the piece and on z's column, y^T rhs < 0: a miss
        iterations_ += lp_.iterations;
        add_lower(p, 1);
        return false;
      }
      if (f == OPTIMAL) s = lp_.run(2, INF, iter_cap(j));
    }
    iterations_ += lp_.iterations;
    s = weighed(s);
    if (s == OPTIMAL) {
      to_codes(j, slot);
      a = lp_.zvalue() * c;
      add_lower(p, 2);
      return true;
    }
    ++fallbacks_;
    const double v = py::cast<double>(fallback_(2, j, i));
    if (std::isnan(v)) return false;
    a = v * c;
    return true;
  }

  // b_ij (times c_i) of a piece the ray meets, from its entry basis; stops at ``stop``.
  double exit(int i, int j, double stop, bool& reached) {
    Piece& p = pieces_[j];
    reached = false;
    last_has_y_ = false;
    setup(j, i);
    mark(j);
    const double c = factors_[i];
    const double lp_stop = stop < INF ? stop / c : INF;
    int* slot = slot_of(p.rays, i);
    bool started = start_at(j, slot) || start_at(j, slot_of(p.entries, i));
    ++solves_, ++chain_lps_;
    lp_.iterations = 0;
    Status s = FAILED;
    if (started) {
      s = lp_.run(2, lp_stop, iter_cap(j));
    } else if (lp_.phase1(iter_cap(j), true) == OPTIMAL) {
      s = lp_.run(2, lp_stop, iter_cap(j));
    }
    iterations_ += lp_.iterations;
    s = weighed(s);
    if (s == OPTIMAL || s == REACHED) {
      to_codes(j, slot);
      if (s == OPTIMAL) {
        add_facet(p);  // leaves the duals in lp_.y
        last_y_ = lp_.y, last_has_y_ = true;
      }
      reached = s == REACHED;
      return lp_.zvalue() * c;
    }
    if (s == UNBOUNDED) return INF;
    ++fallbacks_;
    const double v = py::cast<double>(fallback_(3, j, i));
    return std::isnan(v) ? -INF : v * c;
  }

  // z_i of the union: the end of the chain of intervals from 0, whose first links (the pieces
  // holding the equilibrium) reach ``reach`` (exact); a lower bound >= U once it passes U.
  std::pair<double, bool> chain(int i, double reach, double U) {
    if (others_.empty()) return {reach, true};
    const double c = factors_[i];
    auto slack = [&](double r) { return CHAIN_TOL * std::max(c, r); };  // CHAIN_TOL max(1, r / c), times c
    std::vector<std::pair<double, int>>& order = rest_;
    order.clear();
    for (int j : others_) {
      chain_state_[j] = 0;
      double lo, hi;
      chain_bounds(i, j, lo, hi);
      entry_at_[j] = lo;  // a lower bound until the entry LP replaces it
      if (hi > reach + slack(reach) && lo <= hi) order.emplace_back(j == chain_first_[i] ? INF : hi, j);
    }
    std::sort(order.begin(), order.end(), [](const auto& x, const auto& y) { return x.first > y.first; });
    double R = reach;
    for (bool grown = true; grown;) {
      grown = false;
      for (const auto& [hi, j] : order) {
        if (chain_state_[j] == 2) continue;
        if (hi <= R + slack(R)) break;  // cannot extend R, now or later; sorted: neither can the rest
        if (entry_at_[j] > R + slack(R)) continue;  // not reached yet
        if (covered(j)) {  // a dual of a shorter link bounds it by R
          ++covered_, chain_state_[j] = 2;
          continue;
        }
        if (chain_state_[j] == 0) {
          chain_state_[j] = 1;
          if (!entry(i, j, entry_at_[j])) {
            chain_state_[j] = 2;
            continue;
          }
          if (entry_at_[j] > R + slack(R)) continue;
        }
        bool reached;
        const double b = exit(i, j, U, reached);
        chain_state_[j] = 2;
        if (b > R) {
          R = b, grown = true, chain_first_[i] = j;
          if (reached || R >= U) return {R, std::isinf(R)};
        }
        pool_add();
      }
    }
    return {R, true};
  }

  int search(const std::vector<int>& admissible, double threshold, bool per_direction, double* values, bool* exact) {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    std::fill(values, values + n_dir_, nan);
    std::fill(exact, exact + n_dir_, false);
    const bool thr = !std::isnan(threshold);
    double U = thr && !per_direction ? threshold : INF;
    std::vector<int> order(n_dir_);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int x, int y) { return rank_[x] < rank_[y]; });
    if (thr && !per_direction) {
      // The inequalities bound the directions that were lowest last time: one below t answers no.
      for (int k = 0; k < std::min(n_dir_, 4); ++k) {
        int i = order[k];
        double ub = -INF;
        for (int j : admissible) ub = std::max(ub, upper_bound(i, j));
        for (int j : others_) {  // the chain ends in some piece
          double lo, hi;
          chain_bounds(i, j, lo, hi);
          if (lo <= hi) ub = std::max(ub, hi);
        }
        if (ub < threshold) {
          values[i] = ub;
          return 0;
        }
      }
    }
    for (int i : order) {
      if (progress_ && !progress_.is_none()) progress_(1);
      const double Ui = per_direction ? INF : U;
      std::pair<double, bool> found = direction_value(i, admissible, Ui);
      if (found.second && !std::isinf(found.first)) found = chain(i, found.first, Ui);
      const auto [v, ex] = found;
      values[i] = v, exact[i] = ex;
      if (winner_[i] >= 0) latest_ = winner_[i];
      if (ex && v < U && !per_direction) {
        U = v;
        if (thr && U < threshold) return finish(values, exact, 0);
      }
    }
    if (!thr) return finish(values, exact, -1);
    double zmin = INF;
    for (int i = 0; i < n_dir_; ++i) zmin = std::min(zmin, values[i]);
    return finish(values, exact, zmin >= threshold ? 1 : 0);
  }

  int finish(const double* values, const bool* exact, int meets) {
    std::vector<int> idx(n_dir_);
    std::iota(idx.begin(), idx.end(), 0);
    auto key = [&](int i) { return exact[i] && !std::isnan(values[i]) ? values[i] : INF; };
    std::stable_sort(idx.begin(), idx.end(), [&](int x, int y) { return key(x) < key(y); });
    for (int r = 0; r < n_dir_; ++r) rank_[idx[r]] = r;
    return meets;
  }
};

// -- the pieces' independent bases -------------------------------------------------------------

// The smallest singular value of the rows (r, d) by one-sided Jacobi rotations (accurate to
// rounding relative to the largest, as LAPACK's SVD behind numpy's matrix_rank).
void jacobi_rows(std::vector<double>& a, int r, int d);

// How many singular values of the rows (r, d) exceed tol.
int count_singular_values_above(std::vector<double> a, int r, int d, double tol) {
  jacobi_rows(a, r, d);
  int count = 0;
  for (int p = 0; p < r; ++p) {
    double s2 = 0.0;
    for (int c = 0; c < d; ++c) s2 += a[static_cast<size_t>(p) * d + c] * a[static_cast<size_t>(p) * d + c];
    count += std::sqrt(s2) > tol;
  }
  return count;
}

double smallest_singular_value(std::vector<double> a, int r, int d) {
  jacobi_rows(a, r, d);
  double smallest = INF;
  for (int p = 0; p < r; ++p) {
    double s2 = 0.0;
    for (int c = 0; c < d; ++c) s2 += a[static_cast<size_t>(p) * d + c] * a[static_cast<size_t>(p) * d + c];
    smallest = std::min(smallest, std::sqrt(s2));
  }
  return smallest;
}

// One-sided Jacobi: rotate pairs of rows until they are orthogonal; the row norms are then the
// singular values.
void jacobi_rows(std::vector<double>& a, int r, int d) {
  for (int sweep = 0; sweep < 30; ++sweep) {
    bool rotated = false;
    for (int p = 0; p < r; ++p) {
      for (int q = p + 1; q < r; ++q) {
        double* x = a.data() + static_cast<size_t>(p) * d;
        double* y = a.data() + static_cast<size_t>(q) * d;
        double al = 0.0, be = 0.0, ga = 0.0;
        for (int c = 0; c < d; ++c) al += x[c] * x[c], be += y[c] * y[c], ga += x[c] * y[c];
        if (std::fabs(ga) <= 1e-15 * std::sqrt(al * be) || ga == 0.0) continue;
        rotated = true;
        double zeta = (be - al) / (2.0 * ga);
        double t = (zeta >= 0 ? 1.0 : -1.0) / (std::fabs(zeta) + std::sqrt(1.0 + zeta * zeta));
        double cs = 1.0 / std::sqrt(1.0 + t * t), sn = cs * t;
        for (int c = 0; c < d; ++c) {
          double u = x[c], v = y[c];
          x[c] = cs * u - sn * v;
          y[c] = sn * u + cs * v;
        }
      }
    }
    if (!rotated) break;
  }
}

// All maximal linearly independent subsets of the rows of ``vectors`` (k, d) of size ``rank``,
// in lexicographic order, by depth-first search with Gram-Schmidt residuals (a row is kept when
// its residual exceeds ``tol``); a branch stops when the rows left cannot complete a basis.
// Of those, the sets whose smallest singular value exceeds ``strict`` are returned.
// Returns (bases (P, rank), complete): complete False when more than ``budget`` were found.
int count_singular_values_above(std::vector<double> a, int r, int d, double tol);

py::tuple independent_bases(py::array_t<double, py::array::c_style | py::array::forcecast> vectors, int rank,
                            double tol, double strict, long budget) {
  if (vectors.ndim() != 2) throw std::invalid_argument("independent_bases: expected a (k, d) array");
  const int k = static_cast<int>(vectors.shape(0)), d = static_cast<int>(vectors.shape(1));
  const double* v = vectors.data();
  if (rank < 0) {  // the rank: singular values above ``strict`` (those of the d columns)
    std::vector<double> cols(static_cast<size_t>(d) * k);
    for (int r = 0; r < k; ++r)
      for (int c = 0; c < d; ++c) cols[static_cast<size_t>(c) * k + r] = v[static_cast<size_t>(r) * d + c];
    rank = count_singular_values_above(std::move(cols), d, k, strict);
  }
  std::vector<int> out, chosen;
  std::vector<double> q(static_cast<size_t>(rank) * d);
  bool complete = true;
  long found = 0, kept = 0;

  // Residual of row t against the first ``depth`` orthonormal rows of q, into r.
  auto residual = [&](int t, int depth, double* r) {
    std::memcpy(r, v + static_cast<size_t>(t) * d, sizeof(double) * d);
    for (int a = 0; a < depth; ++a) {
      const double* qa = q.data() + static_cast<size_t>(a) * d;
      double s = 0.0;
      for (int c = 0; c < d; ++c) s += r[c] * qa[c];
      for (int c = 0; c < d; ++c) r[c] -= s * qa[c];
    }
  };
  auto norm = [&](const double* r) {
    double s = 0.0;
    for (int c = 0; c < d; ++c) s += r[c] * r[c];
    return std::sqrt(s);
  };
  // Whether the rows start.. span ``need`` more dimensions beyond q's first ``depth`` rows.
  auto can_complete = [&](int start, int depth, int need) {
    int got = 0;
    std::vector<double> basis(static_cast<size_t>(need) * d);
    std::vector<double> r(d);
    for (int t = start; t < k && got < need; ++t) {
      residual(t, depth, r.data());
      for (int a = 0; a < got; ++a) {
        const double* b = basis.data() + static_cast<size_t>(a) * d;
        double s = 0.0;
        for (int c = 0; c < d; ++c) s += r[c] * b[c];
        for (int c = 0; c < d; ++c) r[c] -= s * b[c];
      }
      double nr = norm(r.data());
      if (nr > tol) {
        for (int c = 0; c < d; ++c) basis[static_cast<size_t>(got) * d + c] = r[c] / nr;
        ++got;
      }
    }
    return got >= need;
  };
  std::vector<double> r(d);
  // Iterative DFS: stack of (next candidate) per depth.
  std::vector<int> next(rank + 1, 0);
  int depth = 0;
  if (rank == 0) {
    return py::make_tuple(py::array_t<int>(std::vector<py::ssize_t>{1, 0}), true, 0);
  }
  next[0] = 0;
  bool entering = true;
  while (depth >= 0) {
    int need = rank - depth;
    if (entering) {
      entering = false;
      if (k - next[depth] < need || !can_complete(next[depth], depth, need)) {
        --depth;
        if (depth >= 0) chosen.pop_back();
        continue;
      }
    }
    int t = next[depth];
    if (t > k - need) {
      --depth;
      if (depth >= 0) chosen.pop_back();
      continue;
    }
    next[depth] = t + 1;
    residual(t, depth, r.data());
    double nr = norm(r.data());
    if (!(nr > tol)) continue;
    for (int c = 0; c < d; ++c) q[static_cast<size_t>(depth) * d + c] = r[c] / nr;
    chosen.push_back(t);
    if (depth + 1 == rank) {
      std::vector<double> rows(static_cast<size_t>(rank) * d);
      for (int a = 0; a < rank; ++a)
        std::memcpy(rows.data() + static_cast<size_t>(a) * d, v + static_cast<size_t>(chosen[a]) * d, sizeof(double) * d);
      if (smallest_singular_value(std::move(rows), rank, d) > strict) {
        out.insert(out.end(), chosen.begin(), chosen.end());
        ++kept;
      }
      chosen.pop_back();
      if (++found > budget) {
        complete = false;
        break;
      }
      continue;
    }
    ++depth;
    next[depth] = t + 1;
    entering = true;
  }
  py::array_t<int> arr(std::vector<py::ssize_t>{static_cast<py::ssize_t>(kept), rank});
  std::copy(out.begin(), out.end(), arr.mutable_data());
  return py::make_tuple(arr, complete, rank);
}

}  // namespace

PYBIND11_MODULE(_kernel, mod) {
  mod.doc() = "The compiled kernel of stability's fast path (see stability/backends/fast.py)";
  py::class_<Kernel>(mod, "Kernel")
      .def(py::init<int, py::array_t<int, py::array::c_style | py::array::forcecast>,
                    py::array_t<int, py::array::c_style | py::array::forcecast>, int>(),
           py::arg("m"), py::arg("members"), py::arg("point_starts"), py::arg("n_dir"))
      .def("piece_columns", [](const Kernel& k, int j) { return k.piece_columns(j); }, py::arg("piece"))
      .def_readwrite("max_iterations", &Kernel::max_iterations)
      .def("evaluate", &Kernel::evaluate, py::arg("at"), py::arg("rhs"), py::arg("rays"), py::arg("factors"),
           py::arg("threshold"), py::arg("per_direction"), py::arg("chain"), py::arg("fallback"), py::arg("progress"))
      .def("intervals", &Kernel::intervals, py::arg("at"), py::arg("rhs"), py::arg("rays"), py::arg("factors"),
           py::arg("pieces"), py::arg("held"), py::arg("fallback"));
  mod.def("independent_bases", &independent_bases, py::arg("vectors"), py::arg("rank"), py::arg("tol"),
          py::arg("strict"), py::arg("budget"));
}
