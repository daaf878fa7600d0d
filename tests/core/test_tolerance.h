#pragma once
/// \file test_tolerance.h
/// The one place core tests take their tolerances from (STYLE.md: "tolerances from one helper"),
/// with the reason for each value, plus relative comparisons and the PLIANT_PRINT_TABLES switch
/// that makes the convergence tests print the tables quoted in docs/ACCURACY.md.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>

namespace pliant::core::test {

/// What a comparison checks; Tolerance() gives its relative bound.
enum class Check {
  /// Linear Euler-Bernoulli nodal values with consistent loads are exact (Tong 1969); only
  /// round-off remains. The equilibrated stiffness of 100 elements has a condition estimate near
  /// 1e7-1e9, so the forward error may reach cond * eps ~ 1e-9 in the worst case.
  kNodalExact,
  /// Static equilibrium of the clamp reaction against the applied loads: the element stiffness
  /// annihilates rigid motions exactly, so only round-off (a few eps times the sum of
  /// |element forces|) remains.
  kEquilibrium,
  /// Two factorisations (block Cholesky, band LU, dense LU, the seed procedure) of the same
  /// matrix: both backward stable, so their answers differ by about cond * eps.
  kSolverAgreement,
  /// The same system written in two frames (handle pose, 10- vs 12-DOF element): the matrices
  /// differ only by orthogonal rotations of the loads and deflections, a few eps each.
  kRigidMotion,
  /// RodSolution::residual of a backward-stable solve on an ordinary problem (a few eps times
  /// the growth factor; block Cholesky has none).
  kResidual,
  /// Residual a solve at the corners of the parameter space must reach (issue 2).
  kExtremeResidual,
  /// Co-rotational against linear at a load where the tip deflection is 1e-6 L: the geometric
  /// nonlinearity is O(deflection / L) = 1e-6 relative, so 1e-5 leaves margin for it.
  kSmallLoadLinear,
  /// Published large-deflection benchmarks (elastica, 45-degree bend, rolled-up beam in the
  /// issue's "aim for 0.5 % with 8-20 elements").
  kPublished,
  /// Converged answers of Newton and modified Newton at a 1e-11 backward-error tolerance: the
  /// forward difference is about cond * 1e-11 relative.
  kConvergedAgreement,
};

/// Relative tolerance of a check.
constexpr double Tolerance(Check c) {
  switch (c) {
    case Check::kNodalExact: return 1e-9;
    case Check::kEquilibrium: return 1e-10;
    case Check::kSolverAgreement: return 1e-10;
    case Check::kRigidMotion: return 1e-12;
    case Check::kResidual: return 1e-12;
    case Check::kExtremeResidual: return 1e-9;
    case Check::kSmallLoadLinear: return 1e-5;
    case Check::kPublished: return 5e-3;
    case Check::kConvergedAgreement: return 1e-9;
  }
  return 0.0;
}

/// Tolerance of check `c` on the forward error of a linear solve whose 1-norm condition estimate
/// is `condition`: Tolerance(c), but never below the first-order bound cond * eps of a backward-
/// stable solve (Higham 2002, eq. 7.2). A cantilever's equilibrated stiffness has cond ~ n^4,
/// about 1e9 at 100 elements, where round-off alone reaches 2e-9..9e-9 relative in nodal values
/// and ~1e-9 in the K01 d1 reaction (measured, docs/ACCURACY.md), so flat 1e-9 / 1e-10 bounds
/// cannot hold there; below ~20 elements cond * eps < 1e-10 and the flat bound applies.
inline double ConditionedTolerance(Check c, double condition) {
  return std::max(Tolerance(c), condition * 2.220446049250313e-16);
}

/// |actual - expected| <= tol * scale (scale > 0: the magnitude the error is relative to).
inline ::testing::AssertionResult RelNear(double actual, double expected, double tol,
                                          double scale) {
  const double err = std::abs(actual - expected);
  if (std::isfinite(actual) && err <= tol * scale) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "actual " << actual << " expected " << expected << " error " << err
         << " relative " << err / scale << " > tol " << tol;
}

/// Same as RelNear with scale = |expected|.
inline ::testing::AssertionResult RelNear(double actual, double expected, double tol) {
  return RelNear(actual, expected, tol, std::max(std::abs(expected), 1e-300));
}

/// |a - b| <= tol * scale for vectors (Euclidean norm).
template <typename A, typename B>
::testing::AssertionResult VecNear(const A& a, const B& b, double tol, double scale) {
  const double err = (a - b).norm();
  if (a.allFinite() && err <= tol * scale) return ::testing::AssertionSuccess();
  std::ostringstream os;
  os << "actual [" << a.transpose() << "] expected [" << b.transpose() << "] error " << err
     << " relative " << err / scale << " > tol " << tol;
  return ::testing::AssertionFailure() << os.str();
}

/// True when PLIANT_PRINT_TABLES=1: convergence tests then print their tables to stdout.
inline bool PrintTables() {
  const char* v = std::getenv("PLIANT_PRINT_TABLES");
  return v != nullptr && std::string(v) == "1";
}

/// Prints a table to stdout when PLIANT_PRINT_TABLES=1 (docs/ACCURACY.md quotes them).
class TablePrinter {
 public:
  explicit TablePrinter(const char* header) {
    if (PrintTables()) std::printf("%s\n", header);
  }
  template <typename... Args>
  void Row(const char* format, Args... args) {
    if (!PrintTables()) return;
    std::printf(format, args...);
    std::printf("\n");
  }
};

/// Observed order of convergence from errors at h and h/2.
inline double ObservedOrder(double error_coarse, double error_fine) {
  return std::log2(error_coarse / error_fine);
}

}  // namespace pliant::core::test
