// The three QP solvers against each other and against the KKT conditions on random strictly convex QPs of
// the controller's size, feasible (some with many active constraints) and infeasible.

#include "servo/active_set_solver.h"
#include "servo/qp_solver.h"
#include "servo/vpquadprog_solver.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>

namespace clearview {
namespace {

enum class Kind { feasible, many_active, infeasible_rows, infeasible_bounds };

struct RandomQp {
  QpProblem problem;
  Kind kind;
  QpVector x0;            ///< a point satisfying every constraint (for feasible kinds)
  Eigen::VectorXd slack;  ///< g = E x0 - slack, slack >= 0
};

/// A strictly convex QP with 14 variables, 28 finite bounds and 10-80 rows, feasible by construction around a
/// point x0 (some rows active there) unless the kind says otherwise.
RandomQp randomQp(std::mt19937& rng, Kind kind) {
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> unit(0, 1);
  RandomQp out{QpProblem(), kind, QpVector::Zero(), Eigen::VectorXd()};
  QpProblem& p = out.problem;
  Eigen::Matrix<double, kDof, kDof> M;
  for (int i = 0; i < kDof; ++i)
    for (int j = 0; j < kDof; ++j)
      M(i, j) = normal(rng);
  p.H = M.transpose() * M + (0.05 + unit(rng)) * QpMatrix::Identity();
  QpVector x0;
  for (int j = 0; j < kDof; ++j)
    x0[j] = normal(rng);
  for (int j = 0; j < kDof; ++j)
    p.c[j] = normal(rng) * (kind == Kind::many_active ? 30.0 : 3.0);
  for (int j = 0; j < kDof; ++j) {
    p.lower[j] = x0[j] - 0.2 - 2 * unit(rng);
    p.upper[j] = x0[j] + 0.2 + 2 * unit(rng);
  }
  const int rows = 10 + static_cast<int>(unit(rng) * 71);
  p.resizeRows(rows);
  out.slack.resize(rows);
  for (int i = 0; i < rows; ++i) {
    QpVector a;
    for (int j = 0; j < kDof; ++j)
      a[j] = normal(rng);
    a.normalize();
    p.E.row(i) = a.transpose();
    // Slack at x0: zero for a quarter of the rows (active there), small otherwise.
    out.slack[i] = unit(rng) < 0.25 ? 0.0 : 0.5 * unit(rng);
    p.g[i] = a.dot(x0) - out.slack[i];
  }
  out.x0 = x0;
  if (kind == Kind::infeasible_rows && rows >= 2) {
    // Two rows that contradict each other: a'x >= a'x0 + 0.5 and -a'x >= -a'x0 + 0.5.
    p.E.row(rows - 1) = -p.E.row(rows - 2);
    p.g[rows - 2] = p.E.row(rows - 2).dot(x0) + 0.5;
    p.g[rows - 1] = p.E.row(rows - 1).dot(x0) + 0.5;
  } else if (kind == Kind::infeasible_bounds) {
    // A row that no point inside the box satisfies.
    QpVector a = QpVector::Ones() / std::sqrt(kDof);
    p.E.row(0) = a.transpose();
    p.g[0] = a.dot(p.upper) + 0.1;
  }
  return out;
}

/// Moves a feasible problem as one control tick does to the next: same structure, slightly different cost,
/// matrix and feasible point, still feasible by construction (x0 stays inside the box, slacks stay >= 0).
void driftProblem(RandomQp& q, std::mt19937& rng) {
  std::normal_distribution<double> normal;
  QpProblem& p = q.problem;
  for (int j = 0; j < kDof; ++j) {
    p.c[j] += 0.05 * normal(rng);
    q.x0[j] = std::clamp(q.x0[j] + 0.005 * normal(rng), p.lower[j], p.upper[j]);
  }
  QpMatrix D;
  for (int i = 0; i < kDof; ++i)
    for (int j = 0; j < kDof; ++j)
      D(i, j) = 0.01 * normal(rng);
  p.H += D.transpose() * D;
  for (int i = 0; i < p.rows(); ++i)
    p.g[i] = p.E.row(i).dot(q.x0) - q.slack[i];
}

/// Runs all three solvers on one problem and checks what the issue asks of them.
class Comparison {
 public:
  Comparison()
      : active_(createQpSolver("active-set")),
        ipopt_(createQpSolver("ipopt")),
        quadprog_(createQpSolver("vpquadprog")) {}

  void reset() {
    active_->reset();
    ipopt_->reset();
    quadprog_->reset();
  }

  /// Solves `p` with the active-set solver (checked against the KKT conditions) and, when `reference`,
  /// with Ipopt and vpQuadProg too (checked against it).
  void run(const QpProblem& p, bool feasible, const std::string& label, bool reference) {
    ++problems_;
    const auto t0 = std::chrono::steady_clock::now();
    active_->solve(p, sa_);
    const auto t1 = std::chrono::steady_clock::now();
    if (reference) ipopt_->solve(p, si_);
    const auto t2 = std::chrono::steady_clock::now();
    if (reference) quadprog_->solve(p, sq_);
    const auto t3 = std::chrono::steady_clock::now();
    seconds_[0] += std::chrono::duration<double>(t1 - t0).count();
    seconds_[1] += std::chrono::duration<double>(t2 - t1).count();
    seconds_[2] += std::chrono::duration<double>(t3 - t2).count();
    if (reference) ++referenced_;

    if (!feasible) {
      ++infeasible_;
      EXPECT_EQ(sa_.status, QpStatus::infeasible) << label;
      if (!reference) return;
      EXPECT_NE(si_.status, QpStatus::optimal) << label;
      EXPECT_NE(sq_.status, QpStatus::optimal) << label;
      return;
    }
    ++feasible_;
    if (reference) ++referenced_feasible_;
    ASSERT_EQ(sa_.status, QpStatus::optimal) << label << " (feasible by construction)";
    const KktResiduals kkt = kktResiduals(p, sa_);
    worst_kkt_ = std::max(worst_kkt_, kkt.max());
    EXPECT_LT(kkt.max(), 1e-8) << label << ": stationarity " << kkt.stationarity << " primal " << kkt.primal
                               << " dual " << kkt.dual << " compl " << kkt.complementarity;
    active_rows_ += (sa_.lambda.array() > 0).count() + (sa_.mu_lower.array() > 0).count() +
                    (sa_.mu_upper.array() > 0).count();
    if (!reference) return;
    // Whatever a solver calls optimal must be feasible.
    for (const QpSolution* s : {&si_, &sq_})
      if (s->status == QpStatus::optimal) {
        EXPECT_LT(p.maxViolation(s->x), 1e-6) << label;
      }
    if (si_.status != QpStatus::optimal || sq_.status != QpStatus::optimal) return;
    ++all_optimal_;
    for (const QpSolution* s : {&si_, &sq_}) {
      const double rel = std::abs(s->cost - sa_.cost) / std::max(1.0, std::abs(sa_.cost));
      worst_cost_ = std::max(worst_cost_, rel);
      EXPECT_LT(rel, 1e-6) << label << " " << (s == &si_ ? "ipopt" : "vpquadprog") << " cost " << s->cost
                           << " vs active-set " << sa_.cost << " (" << p.rows() << " rows)";
    }
  }

  void print() const {
    std::printf(
        "QPs: %d (%d feasible, %d infeasible), all checked against KKT; %d also solved by Ipopt and "
        "vpQuadProg: all three optimal on %d of their %d feasible\n",
        problems_, feasible_, infeasible_, referenced_, all_optimal_, referenced_feasible_);
    std::printf(
        "mean active constraints at the optimum %.1f; worst relative cost difference %.2e; worst KKT "
        "residual of active-set %.2e\n",
        double(active_rows_) / std::max(1, feasible_), worst_cost_, worst_kkt_);
    std::printf("solve time in total: active-set %.3f s, ipopt %.3f s, vpquadprog %.3f s\n", seconds_[0],
                seconds_[1], seconds_[2]);
  }

  int problems() const { return problems_; }
  int referenced() const { return referenced_; }
  int referencedFeasible() const { return referenced_feasible_; }
  int allOptimal() const { return all_optimal_; }
  int infeasible() const { return infeasible_; }

 private:
  std::unique_ptr<QpSolver> active_, ipopt_, quadprog_;
  QpSolution sa_, si_, sq_;
  int problems_ = 0, feasible_ = 0, infeasible_ = 0, all_optimal_ = 0, referenced_ = 0,
      referenced_feasible_ = 0;
  long active_rows_ = 0;
  double worst_kkt_ = 0, worst_cost_ = 0, seconds_[3] = {0, 0, 0};
};

Kind randomKind(std::mt19937& rng) {
  const double u = std::uniform_real_distribution<double>(0, 1)(rng);
  return u < 0.55   ? Kind::feasible
         : u < 0.85 ? Kind::many_active
         : u < 0.95 ? Kind::infeasible_rows
                    : Kind::infeasible_bounds;
}

bool isFeasible(Kind k) {
  return k == Kind::feasible || k == Kind::many_active;
}

// 200 unrelated problems solved cold, then 100 sequences of 10 ticks each in which the data drifts as from
// one control tick to the next and every solver warm-starts from its own previous answer; one tick in the
// middle of each sequence is made infeasible, as a controller can meet, and the solvers must recover after
// it. The active-set solver meets the KKT conditions on all 1200; Ipopt and vpQuadProg (which take most of
// the time) agree with it on a quarter of them.
TEST(QpSolvers, AgreeAndSatisfyKktOnRandomProblems) {
  std::mt19937 rng(20261213);
  Comparison cmp;
  for (int n = 0; n < 200; ++n) {
    const Kind kind = randomKind(rng);
    const RandomQp q = randomQp(rng, kind);
    cmp.reset();  // unrelated problems: no warm start across them
    cmp.run(q.problem, isFeasible(kind), "cold problem " + std::to_string(n), n % 4 == 0);
  }
  for (int seq = 0; seq < 100; ++seq) {
    RandomQp q = randomQp(rng, seq % 2 ? Kind::many_active : Kind::feasible);
    q.problem.structure_id = 1000 + seq;
    cmp.reset();
    for (int tick = 0; tick < 10; ++tick) {
      const std::string label = "sequence " + std::to_string(seq) + " tick " + std::to_string(tick);
      if (tick == 5) {
        QpProblem contradiction = q.problem;  // same structure: E0 x >= 1 and -E0 x >= 1 cannot both hold
        contradiction.E.row(1) = -contradiction.E.row(0);
        contradiction.g[0] = contradiction.g[1] = 1.0;
        cmp.run(contradiction, false, label + " (infeasible)", seq % 4 == 0);
        continue;
      }
      if (tick > 0) driftProblem(q, rng);
      ASSERT_LE(q.problem.maxViolation(q.x0), 1e-12) << "test setup: " << label;
      cmp.run(q.problem, true, label, seq % 4 == 0);
    }
  }
  cmp.print();
  EXPECT_GE(cmp.problems(), 1200);
  EXPECT_GT(cmp.infeasible(), 100);
  // The slow reference solvers run on a quarter (every 4th cold problem and every 4th warm-started
  // sequence, whole), and the comparison must actually have happened on most of those.
  EXPECT_GE(cmp.referenced(), 300);
  EXPECT_GT(cmp.allOptimal(), cmp.referencedFeasible() * 9 / 10);
}

// Linearly dependent rows, as the controller's constraints produce them (the same occlusion row from two
// edges meeting at a vertex, a FoV row and an occlusion row along one direction, an equality written as two
// inequalities): scaled copies (1e-3 and 1e3), sums of rows and opposite pairs. The active-set solver must
// still find the optimum, agree with Ipopt and satisfy the KKT conditions, never report numerical_error.
TEST(ActiveSetSolver, DependentRowsAreHandledByTheDualStep) {
  std::mt19937 rng(515);
  auto active = createQpSolver("active-set"), ipopt = createQpSolver("ipopt");
  int solved = 0;
  for (int n = 0; n < 150; ++n) {
    RandomQp q = randomQp(rng, Kind::many_active);
    QpProblem& p = q.problem;
    const int m = p.rows();
    int tight = 0;  // a row active at x0, for the opposite pair
    while (tight < m - 1 && q.slack[tight] > 0)
      ++tight;
    std::vector<std::pair<QpVector, double>> extra;
    for (double scale : {1e-3, 1e3})
      extra.emplace_back(scale * p.E.row(n % m).transpose(), scale * p.g[n % m]);
    extra.emplace_back((p.E.row(0) + p.E.row(1)).transpose(), p.g[0] + p.g[1]);
    extra.emplace_back((p.E.row(2) - 0.5 * p.E.row(3)).transpose(),
                       p.E.row(2).dot(q.x0) - 0.5 * p.E.row(3).dot(q.x0));
    if (q.slack[tight] == 0) extra.emplace_back(-p.E.row(tight).transpose(), -p.g[tight]);
    p.resizeRows(m + static_cast<int>(extra.size()));
    for (size_t k = 0; k < extra.size(); ++k) {
      p.E.row(m + k) = extra[k].first.transpose();
      p.g[m + k] = extra[k].second;
    }
    ASSERT_LE(p.maxViolation(q.x0), 1e-9) << "test setup " << n;
    QpSolution sa, si;
    active->reset();
    active->solve(p, sa);
    ipopt->solve(p, si);
    ASSERT_EQ(sa.status, QpStatus::optimal) << "problem " << n << ": " << toString(sa.status);
    const KktResiduals kkt = kktResiduals(p, sa);
    EXPECT_LT(kkt.max(), 1e-7) << "problem " << n;
    if (si.status == QpStatus::optimal) {
      EXPECT_NEAR(p.cost(sa.x), p.cost(si.x), 1e-5 * (1 + std::abs(p.cost(si.x)))) << "problem " << n;
      ++solved;
    }
  }
  EXPECT_GT(solved, 120);
}

// ViSP 3.5's vpQuadProg overflows the heap (vpMatrix::qrPivot) when the rows it works on are linearly
// dependent (issue 12: 71 to 187 crashes in 300 QPs per kind). VpQuadProgSolver preconditions the rows; on
// the four kinds of dependence it must neither crash nor disagree with the active-set solver.
TEST(VpQuadProgSolver, DependentRowsNeitherCrashNorMislead) {
  std::mt19937 rng(1212);
  auto quadprog = createQpSolver("vpquadprog"), active = createQpSolver("active-set");
  const char* kinds[] = {"duplicated", "scaled", "zero", "opposite pair"};
  constexpr int kPerKind = 25;  // vpQuadProg takes about 0.3 s on one of these
  for (int kind = 0; kind < 4; ++kind) {
    int agreed = 0;
    for (int n = 0; n < kPerKind; ++n) {
      RandomQp q = randomQp(rng, n % 2 ? Kind::many_active : Kind::feasible);
      QpProblem& p = q.problem;
      const int m = p.rows();
      std::vector<std::pair<QpVector, double>> extra;
      for (int k = 0; k < 3; ++k) {
        const int i = (n + 7 * k) % m;
        if (kind == 0) extra.emplace_back(p.E.row(i).transpose(), p.g[i]);
        if (kind == 1) extra.emplace_back(5.0 * (k + 1) * p.E.row(i).transpose(), 5.0 * (k + 1) * p.g[i]);
        if (kind == 2) extra.emplace_back(QpVector::Zero(), -1.0 - k);  // 0 >= -1: always true
        if (kind == 3) {  // an equality written as two rows, at x0
          const double at = p.E.row(i).dot(q.x0);
          p.g[i] = at;
          extra.emplace_back(-p.E.row(i).transpose(), -at);
        }
      }
      p.resizeRows(m + static_cast<int>(extra.size()));
      for (size_t k = 0; k < extra.size(); ++k) {
        p.E.row(m + k) = extra[k].first.transpose();
        p.g[m + k] = extra[k].second;
      }
      ASSERT_LE(p.maxViolation(q.x0), 1e-9) << "test setup";
      QpSolution sq, sa;
      quadprog->solve(p, sq);  // a crash here ends the test program
      active->solve(p, sa);
      ASSERT_EQ(sa.status, QpStatus::optimal) << kinds[kind] << " " << n;
      if (sq.status != QpStatus::optimal) continue;
      EXPECT_NEAR(p.cost(sq.x), p.cost(sa.x), 1e-6 * (1 + std::abs(p.cost(sa.x)))) << kinds[kind] << " " << n;
      EXPECT_LT(kktResiduals(p, sq).max(), 1e-6) << kinds[kind] << " " << n;
      ++agreed;
    }
    std::printf("vpquadprog on %s rows: optimal and agreeing on %d of %d\n", kinds[kind], agreed, kPerKind);
    EXPECT_GE(agreed, kPerKind * 4 / 5) << kinds[kind];
  }
}

TEST(ActiveSetSolver, WarmStartGivesTheSameAnswerWithFewerIterations) {
  std::mt19937 rng(7);
  ActiveSetSolver solver;
  RandomQp q = randomQp(rng, Kind::many_active);
  q.problem.structure_id = 42;
  QpSolution cold, warm;
  solver.solve(q.problem, cold);
  ASSERT_EQ(cold.status, QpStatus::optimal);
  // A slightly different problem with the same structure, as from one tick to the next.
  q.problem.c += 1e-3 * QpVector::Ones();
  ActiveSetSolver fresh;
  QpSolution reference;
  fresh.solve(q.problem, reference);
  solver.solve(q.problem, warm);
  ASSERT_EQ(warm.status, QpStatus::optimal);
  EXPECT_LT((warm.x - reference.x).norm(), 1e-9);
  EXPECT_LE(warm.iterations, reference.iterations);
  std::printf("iterations: cold %d, warm %d\n", reference.iterations, warm.iterations);
}

TEST(ActiveSetSolver, ReportsIterationLimitAndBadData) {
  std::mt19937 rng(8);
  ActiveSetOptions options;
  options.max_iterations = 1;
  ActiveSetSolver capped(options);
  RandomQp q = randomQp(rng, Kind::many_active);
  QpSolution s;
  capped.solve(q.problem, s);
  EXPECT_EQ(s.status, QpStatus::iteration_limit);

  ActiveSetSolver solver;
  QpProblem bad = q.problem;
  bad.H(0, 0) = -10;  // not positive definite
  solver.solve(bad, s);
  EXPECT_EQ(s.status, QpStatus::numerical_error);
  bad = q.problem;
  bad.c[3] = NAN;
  solver.solve(bad, s);
  EXPECT_EQ(s.status, QpStatus::numerical_error);
}

TEST(QpSolvers, FactoryKnowsEveryNameAndRejectsOthers) {
  for (const std::string& name : qpSolverNames())
    EXPECT_EQ(createQpSolver(name)->name(), name);
  try {
    createQpSolver("qpoases");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'qpoases'"), std::string::npos);
  }
}

}  // namespace
}  // namespace clearview
