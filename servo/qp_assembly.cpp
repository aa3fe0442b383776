#include "servo/qp_assembly.h"

#include <chrono>
#include <stdexcept>

namespace clearview {
namespace {

long long nowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// FNV-1a, to fingerprint which constraints produced which rows.
std::uint64_t mix(std::uint64_t h, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) {
    h ^= (v >> (8 * i)) & 0xff;
    h *= 1099511628211ull;
  }
  return h;
}

}  // namespace

const char* toString(ConstraintRole role) {
  switch (role) {
    case ConstraintRole::limits:
      return "limits";
    case ConstraintRole::field_of_view:
      return "field_of_view";
    case ConstraintRole::protects_view:
      return "protects_view";
    case ConstraintRole::safety:
      return "safety";
  }
  return "unknown";
}

void QpAssembly::begin() {
  start_ns_ = nowNs();
  problem_.H.setZero();
  problem_.c.setZero();
  problem_.clearConstraints();
  constraint_count_ = 0;
  structure_hash_ = 1469598103934665603ull;
}

void QpAssembly::addTask(const Task& task, double weight) {
  task.compute(rows_);
  problem_.H.noalias() += weight * rows_.A.transpose() * rows_.A;
  problem_.c.noalias() -= weight * rows_.A.transpose() * rows_.b;
}

void QpAssembly::addTask(const Task& task, const TaskVector& weights) {
  task.compute(rows_);
  if (weights.size() != rows_.A.rows())
    throw std::invalid_argument("task '" + task.name() + "' has " + std::to_string(rows_.A.rows()) +
                                " rows but " + std::to_string(weights.size()) + " weights");
  problem_.H.noalias() += rows_.A.transpose() * weights.asDiagonal() * rows_.A;
  problem_.c.noalias() -= rows_.A.transpose() * weights.asDiagonal() * rows_.b;
}

void QpAssembly::addConstraint(Constraint& constraint, ConstraintRole role) {
  if (constraint_count_ == kMaxConstraints)
    throw std::length_error("more than " + std::to_string(kMaxConstraints) + " constraints in one QP");
  if ((role == ConstraintRole::protects_view || role == ConstraintRole::safety))
    for (int i = 0; i < constraint_count_; ++i)
      if (reports_[i].role == role)
        throw std::logic_error("two constraints of role " + std::string(toString(role)) +
                               " in one QP: " + reports_[i].constraint->name() + " and " + constraint.name());
  ConstraintReport& r = reports_[constraint_count_++];
  r.constraint = &constraint;
  r.role = role;
  r.first_row = problem_.rows();
  r.margin = constraint.apply(problem_);
  r.rows = problem_.rows() - r.first_row;
  structure_hash_ = mix(mix(structure_hash_, reinterpret_cast<std::uintptr_t>(&constraint)), r.rows);
}

RowRange QpAssembly::rowsOf(ConstraintRole role) const {
  for (int i = 0; i < constraint_count_; ++i)
    if (reports_[i].role == role) return {reports_[i].first_row, reports_[i].rows};
  return {};
}

const QpProblem& QpAssembly::finish() {
  problem_.H.diagonal().array() += regularisation_;
  problem_.structure_id = structure_hash_;
  build_us_ = (nowNs() - start_ns_) * 1e-3;
  return problem_;
}

}  // namespace clearview
