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
// The LPs are those of simplex.hpp. Bases are stored in union terms: a column index >= 0, Z_CODE
// for z, ART(r).
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <string>
#include <vector>

#include "simplex.hpp"

namespace py = pybind11;

namespace {

constexpr int EMPTY = INT_MIN;
constexpr int Z_CODE = -1;
inline int art_code(int r) { return -2 - r; }
inline bool is_art_code(int c) { return c <= -2 && c != EMPTY; }
inline int art_row(int c) { return -2 - c; }

constexpr double FARKAS_TOL = 1e-7;  // y^T rhs below -this (relative) refutes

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

// The inverse of each direction's basis in one slot array of a piece (D x m x m, sized on first
// use), valid while version_ is ver[i]: an optimal basis stays optimal under a new rhs (its duals
// do not depend on it), so x_B = B^-1 rhs >= 0 certifies it again without an LP.
struct Kept {
  std::vector<double> inv;
  std::vector<long> ver;
  std::vector<char> optimal;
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
    // 4 MB at most per kernel (an engine keeps up to 64): small piece sets, where LPs are few and cheap
    slot_inverses_ = 2.0 * n_pieces_ * n_dir_ * m_ * m_ <= 5e5;
    rays_kept_.resize(n_pieces_), entries_kept_.resize(n_pieces_);  // empty until used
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
    const Release release{this};
    std::vector<int> admissible = admissibility();
    set_others(admissible, chain);
    py::array_t<double> values(n_dir_);
    py::array_t<bool> exact(n_dir_);
    int meets = -1;
    limit_ = -1;
    std::fill(values.mutable_data(), values.mutable_data() + n_dir_, std::numeric_limits<double>::quiet_NaN());
    std::fill(exact.mutable_data(), exact.mutable_data() + n_dir_, false);
    if (!admissible.empty()) meets = search(admissible, threshold, per_direction, values.mutable_data(), exact.mutable_data());
    warm_ = true;
    py::array_t<int> adm(static_cast<py::ssize_t>(admissible.size()));
    std::copy(admissible.begin(), admissible.end(), adm.mutable_data());
    py::dict stats;
    stats["lp_solves"] = solves_, stats["equilibrium_lps"] = eq_lps_, stats["ray_lps"] = solves_ - eq_lps_;
    stats["certified_rays"] = certified_, stats["shared_certificates"] = shared_certificates_;
    stats["iterations"] = iterations_, stats["fallbacks"] = fallbacks_, stats["bounded_by_duals"] = covered_;
    stats["chain_lps"] = chain_lps_;
    return py::make_tuple(adm, values, exact, meets, stats, limit_);
  }

  // Whether some piece holds the undisturbed equilibrium (evaluate's admissible set is not
  // empty): the pieces in turn, the one that held last time first, until one does; no ray LP.
  bool equilibrium(py::array_t<double, py::array::c_style | py::array::forcecast> at,
                   py::array_t<double, py::array::c_style | py::array::forcecast> rhs,
                   py::array_t<double, py::array::c_style | py::array::forcecast> rays,
                   py::array_t<double, py::array::c_style | py::array::forcecast> factors, py::object fallback) {
    load(at, rhs, rays, factors, fallback, py::none());
    const Release release{this};
    return any_holds();
  }

  // Many right-hand sides of one layout (rows of ``rhs``, B x m, each unit-free as evaluate's) in
  // one call, each answered as evaluate (or equilibrium, ``equilibrium_only``) would answer it
  // alone after the rows before it: the kept bases, inequalities and Farkas rays carry from one
  // row to the next; ``thresholds`` (B,) are the rows' (nan: none). Returns (feasible (B,), z (B,):
  // the least value over the directions, nan where infeasible, a bound where a threshold query
  // stopped short, exact (B,): whether
  // z is the value itself, meets (B,): 1 / 0 under a threshold, -1 without, stats). The fallback
  // reads the row being solved from current_rhs().
  py::tuple batch(py::array_t<double, py::array::c_style | py::array::forcecast> at,
                  py::array_t<double, py::array::c_style | py::array::forcecast> rhs,
                  py::array_t<double, py::array::c_style | py::array::forcecast> rays,
                  py::array_t<double, py::array::c_style | py::array::forcecast> factors,
                  py::array_t<double, py::array::c_style | py::array::forcecast> thresholds, bool chain,
                  bool equilibrium_only, py::object fallback) {
    if (rhs.ndim() != 2 || rhs.shape(1) != m_) throw std::invalid_argument("kernel: rhs rows of the wrong shape");
    const py::ssize_t count = rhs.shape(0);
    if (thresholds.size() != count) throw std::invalid_argument("kernel: one threshold per rhs row");
    for (py::ssize_t k = 0; k < rhs.size(); ++k)
      if (!std::isfinite(rhs.data()[k])) throw std::invalid_argument("kernel: rhs must be finite");
    py::array_t<bool> feasible(count), exact(count);
    py::array_t<double> z(count);
    py::array_t<signed char> meets(count);
    bool* f = feasible.mutable_data();
    bool* e = exact.mutable_data();
    double* v = z.mutable_data();
    signed char* t = meets.mutable_data();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    std::vector<double> values(n_dir_);
    std::unique_ptr<bool[]> ex(new bool[n_dir_]);
    for (py::ssize_t b = 0; b < count; ++b) {
      const double* row = rhs.data() + b * m_;
      if (b == 0) {
        py::array_t<double> first(m_);
        std::copy(row, row + m_, first.mutable_data());
        load(at, first, rays, factors, fallback, py::none());
      } else {
        load_rhs(row);
      }
      const Release release{this, b + 1 == count};
      v[b] = nan, e[b] = false, t[b] = -1;
      warm_ = warm_ || b > 0;
      if (equilibrium_only) {
        f[b] = any_holds();
        continue;
      }
      std::vector<int> admissible = admissibility();
      set_others(admissible, chain);
      f[b] = !admissible.empty();
      if (!f[b]) continue;
      const double limit = thresholds.data()[b];
      t[b] = static_cast<signed char>(search(admissible, limit, false, values.data(), ex.get()));
      // As evaluate's Result: without a threshold z is the least exact value (the search proved
      // the others at least that); under one, the least value, exact only if all are.
      double least = INF, least_exact = INF;
      bool all = true, any = false, any_exact = false;
      for (int i = 0; i < n_dir_; ++i) {
        if (std::isnan(values[i])) {
          all = all && ex[i];
          continue;
        }
        least = std::min(least, values[i]), any = true;
        if (ex[i]) least_exact = std::min(least_exact, values[i]), any_exact = true;
        all = all && ex[i];
      }
      if (std::isnan(limit)) {
        v[b] = any_exact ? least_exact : nan, e[b] = any_exact;
      } else {
        v[b] = all ? least_exact : (any ? least : nan), e[b] = all;
      }
    }
    py::dict stats;
    stats["lp_solves"] = solves_, stats["equilibrium_lps"] = eq_lps_, stats["ray_lps"] = solves_ - eq_lps_;
    stats["certified_rays"] = certified_, stats["shared_certificates"] = shared_certificates_;
    stats["iterations"] = iterations_, stats["fallbacks"] = fallbacks_;
    return py::make_tuple(feasible, z, exact, meets, stats);
  }

  // The right-hand side being solved (what a fallback of batch() needs).
  py::array_t<double> current_rhs() const {
    py::array_t<double> out(m_);
    std::copy(rhs_.begin(), rhs_.end(), out.mutable_data());
    return out;
  }

  // The contact points of the basis that held the equilibrium at the last equilibrium() call
  // (its columns' points, in order, each once; artificial and z columns left out): a superset
  // of the points the equilibrium's weights use. Empty when no piece held or when the fallback
  // (not a kept basis) answered.
  py::array_t<int> held_points() const {
    std::vector<int> out;
    if (held_ >= 0 && held_ < n_pieces_) {
      for (int c : pieces_[held_].eq) {
        if (c < 0) continue;
        int q = static_cast<int>(std::upper_bound(point_starts_.begin(), point_starts_.end(), c) -
                                 point_starts_.begin()) - 1;
        if (std::find(out.begin(), out.end(), q) == out.end()) out.push_back(q);
      }
      std::sort(out.begin(), out.end());
    }
    py::array_t<int> arr(static_cast<py::ssize_t>(out.size()));
    std::copy(out.begin(), out.end(), arr.mutable_data());
    return arr;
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
    const Release release{this};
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
  bool any_holds() {
    std::vector<int> vars;
    if (held_ >= 0 && held_ < n_pieces_ && holds(held_, vars)) return true;
    for (int j = 0; j < n_pieces_; ++j)
      if (j != held_ && holds(j, vars)) {
        held_ = j;
        return true;
      }
    held_ = -1;
    return false;
  }

  // A new right-hand side (m values, unit-free) under the loaded A and rays.
  void load_rhs(const double* rhs) {
    for (auto& w : winners_) w.z = -INF;
    rhs_.assign(rhs, rhs + m_);
    rhs_scale_ = 1.0;
    for (double v : rhs_) rhs_scale_ = std::max(rhs_scale_, std::fabs(v));
    for (auto& f : shared_) {
      f.yr = 0.0;
      for (int r = 0; r < m_; ++r) f.yr += f.y[r] * rhs_[r];
    }
  }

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
    rays_.assign(rays.data(), rays.data() + 6 * n_dir_);
    factors_.assign(factors.data(), factors.data() + n_dir_);
    fallback_ = fallback;
    progress_ = progress;
    solves_ = fallbacks_ = certified_ = eq_lps_ = shared_certificates_ = covered_ = chain_lps_ = 0;
    iterations_ = 0;
    load_rhs(rhs.data());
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
  std::vector<int> winner_, rank_, order_;
  int limit_ = -1;  // evaluate's limiting direction, from finish() (-1: none ranked)
  std::vector<Winner> winners_;
  long version_ = 0;
  bool keep_inverses_ = true;  // per-piece inverses, unless they would take too much memory
  bool slot_inverses_ = true;  // per-piece, per-direction inverses of ray, entry and exit bases (Kept)
  bool warm_ = false;          // an evaluation ran before: slot inverses are kept from now on
  std::vector<Kept> rays_kept_, entries_kept_;  // per piece (apart from Piece: its loops stay compact)
  std::vector<int> vars_, first_;
  std::vector<std::pair<double, int>> rest_;
  int latest_ = -1;
  std::vector<int> local_, stamp_;
  int stamp_id_ = 0, marked_ = -1;
  Simplex lp_;
  py::object fallback_, progress_;
  int held_ = -1;  // the piece that held the equilibrium at the last equilibrium() call
  // Drops the call's Python callbacks when it returns or throws: a fallback closure refers to the
  // Python object that owns this kernel, and a reference kept here made a cycle through C++ that
  // Python's collector cannot see (every evicted kernel leaked, about 1.6 MB each on 26 contacts).
  struct Release {
    Kernel* kernel;
    bool last = true;  // false inside a batch: the rows after this one still need them
    ~Release() {
      if (!last && !std::uncaught_exceptions()) return;
      kernel->fallback_ = py::none();
      kernel->progress_ = py::none();
    }
  };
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
      if (holds(j, vars)) out.push_back(j);
    }
    return out;
  }

  // Whether piece j holds the undisturbed equilibrium for the loaded rhs: its kept basis, another
  // piece's feasible basis, a kept Farkas ray, else its own phase-1 LP.
  bool holds(int j, std::vector<int>& vars) {
    Piece& p = pieces_[j];
    setup(j, -1);
    mark(j);
    if (try_eq_basis(j, p.eq, vars)) {
      remember_feasible(p.eq);
      return true;
    }
    if (p.farkas >= 0 && p.farkas < static_cast<int>(shared_.size()) && refuted_by(shared_[p.farkas], j)) return false;
    for (size_t b = feasible_.size(); b-- > 0;) {
      p.eq_version = -1;  // another basis: its inverse is not p.eq_inv
      if (try_eq_basis(j, feasible_[b], vars)) {
        ++shared_certificates_;
        return true;
      }
    }
    for (size_t f = shared_.size(); f-- > 0;) {  // the latest first
      if (refuted_by(shared_[f], j)) {
        p.farkas = static_cast<int>(f);
        ++shared_certificates_;
        return false;
      }
    }
    return equilibrium_lp(j);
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

  // Whether the basis ``codes`` (union codes, m of them) has z's column.
  bool has_z(const std::vector<int>& codes) const {
    return static_cast<int>(codes.size()) == m_ && std::find(codes.begin(), codes.end(), Z_CODE) != codes.end();
  }
  // z (LP units) of the basis ``codes`` with the inverse ``binv`` under this rhs, x_B = B^-1 rhs,
  // when it is primal feasible (as primal_feasible(true)) with weights within MAX_WEIGHT (as
  // max_weight): the checks of loading it into the simplex, without loading it; nan otherwise
  // (also when z's column is not in it).
  double basis_z(const double* binv, const int* codes) const {
    double z = std::numeric_limits<double>::quiet_NaN(), weight = 0.0;
    for (int r = 0; r < m_; ++r) {
      double x = 0.0;
      for (int c = 0; c < m_; ++c) x += binv[r * m_ + c] * rhs_[c];
      if (x < -PRIMAL_TOL || (is_art_code(codes[r]) && x > PRIMAL_TOL)) return std::numeric_limits<double>::quiet_NaN();
      if (codes[r] == Z_CODE) z = std::max(x, 0.0);
      else weight = std::max(weight, std::fabs(x));
    }
    return weight <= MAX_WEIGHT ? z : std::numeric_limits<double>::quiet_NaN();
  }
  // Phase 2's duals (cost zsign on z) of the basis ``codes`` with the inverse ``binv``: zsign times
  // the row of B^-1 at z's row, into last_y_.
  void basis_duals(const double* binv, const int* codes, double zsign) {
    for (int r = 0; r < m_; ++r)
      if (codes[r] == Z_CODE) {
        last_y_.resize(m_);
        for (int k = 0; k < m_; ++k) last_y_[k] = zsign * binv[r * m_ + k];
        last_has_y_ = true;
      }
  }

  // Keep lp_'s inverse for direction i's slot of ``kept`` (its basis just written by to_codes).
  void keep_slot(Kept& kept, int i, bool optimal) {
    if (!slot_inverses_ || !warm_) return;  // a first evaluation may be the only one: no memory for it
    const size_t mm = static_cast<size_t>(m_) * m_;
    if (kept.ver.empty()) kept.inv.resize(mm * n_dir_), kept.ver.assign(n_dir_, -1), kept.optimal.assign(n_dir_, 0);
    std::copy(lp_.binv.begin(), lp_.binv.end(), kept.inv.begin() + mm * i);
    kept.ver[i] = version_, kept.optimal[i] = optimal;
  }
  // basis_z of direction i's kept basis ``codes`` of ``kept``, nan unless its inverse is kept
  // under this matrix and these rays; ``optimal``: whether it was optimal when kept.
  double kept_z(const Kept& kept, const int* codes, int i, bool& optimal) const {
    if (kept.ver.empty() || kept.ver[i] != version_ || codes[0] == EMPTY) return std::numeric_limits<double>::quiet_NaN();
    optimal = kept.optimal[i];
    return basis_z(kept.inv.data() + static_cast<size_t>(m_) * m_ * i, codes);
  }
  // basis_duals of direction i's kept basis ``codes`` of ``kept``.
  void kept_duals(const Kept& kept, const int* codes, int i, double zsign) {
    basis_duals(kept.inv.data() + static_cast<size_t>(m_) * m_ * i, codes, zsign);
  }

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
    const double c = factors_[i];
    Winner& w = winners_[i];
    const bool winner_z = w.piece == j && w.version == version_ && has_z(w.codes);
    if (winner_z) {  // the kept winner's basis under the new rhs, without loading it into the simplex
      const double z = basis_z(w.binv.data(), w.codes.data()) * c;
      if (!std::isnan(z) && (w.optimal || z >= stop)) {
        ++certified_;
        w.z = std::max(w.z, z);
        reached = !w.optimal;
        if (w.optimal) basis_duals(w.binv.data(), w.codes.data(), 1.0);
        return z;
      }
    }
    int* slot = slot_of(p.rays, i);
    bool kept_optimal = false;
    const double kept = kept_z(rays_kept_[j], slot, i, kept_optimal);
    if (!std::isnan(kept) && (kept_optimal || kept * c >= stop)) {  // this pair's basis last time, still feasible
      const double z = kept * c;
      ++certified_;
      reached = !kept_optimal;
      if (kept_optimal) kept_duals(rays_kept_[j], slot, i, 1.0);
      if (z >= w.z) {
        const double* inv = rays_kept_[j].inv.data() + static_cast<size_t>(m_) * m_ * i;
        w.piece = j, w.version = version_, w.z = z, w.optimal = kept_optimal;
        w.codes.assign(slot, slot + m_);
        w.binv.assign(inv, inv + static_cast<size_t>(m_) * m_);
      }
      return z;
    }
    setup(j, i);
    mark(j);
    const double lp_stop = stop < INF ? stop / c : INF;
    std::vector<int>& vars = vars_;
    if (w.piece == j && w.version == version_ && !winner_z && to_local(j, w.codes, vars) && lp_.load(vars, false)) {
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
      keep_slot(rays_kept_[j], i, s == OPTIMAL);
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
    const double c = factors_[i];
    int* slot = slot_of(p.entries, i);
    bool kept_optimal = false;
    const double kept = kept_z(entries_kept_[j], slot, i, kept_optimal);
    if (!std::isnan(kept) && kept_optimal) {  // last time's entry basis, still feasible: still optimal
      ++certified_;
      a = kept * c;
      return true;
    }
    setup(j, i);
    mark(j);
    lp_.zsign = -1.0;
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
      keep_slot(entries_kept_[j], i, true);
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
    const double c = factors_[i];
    int* slot = slot_of(p.rays, i);
    bool kept_optimal = false;
    const double kept = kept_z(rays_kept_[j], slot, i, kept_optimal);
    if (!std::isnan(kept) && (kept_optimal || kept * c >= stop)) {  // the same LP as ray()'s: its kept basis
      ++certified_;
      reached = !kept_optimal;
      if (kept_optimal) kept_duals(rays_kept_[j], slot, i, 1.0);
      return kept * c;
    }
    setup(j, i);
    mark(j);
    const double lp_stop = stop < INF ? stop / c : INF;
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
      keep_slot(rays_kept_[j], i, s == OPTIMAL);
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
    std::vector<int>& order = order_;  // the directions by last rank (rank_ is a permutation)
    order.resize(n_dir_);
    for (int i = 0; i < n_dir_; ++i) order[rank_[i]] = i;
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
    limit_ = idx[0];  // the least exact value's direction (the first of equals, as numpy's argmin)
    return meets;
  }
};

}  // namespace
