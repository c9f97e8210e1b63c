// The pieces' independent bases (``independent_bases``, for stability/pieces.py): all maximal
// linearly independent subsets of a set of rows, with the singular values that tell them apart.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <vector>

#include "simplex.hpp"  // INF

namespace py = pybind11;

namespace {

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
