#include "estimation/kkt.h"

#include "formats/errors.h"

namespace longhaul {

namespace internal {
std::unique_ptr<KktSolver> MakeDenseKktSolver(int horizon, int num_parameters);
std::unique_ptr<KktSolver> MakeSparseKktSolver(int horizon, int num_parameters);
std::unique_ptr<KktSolver> MakeRiccatiKktSolver(int horizon, int num_parameters);
}  // namespace internal

const char* KktBackendName(KktBackend backend) {
  switch (backend) {
    case KktBackend::kDense:
      return "dense";
    case KktBackend::kSparse:
      return "sparse";
    case KktBackend::kRiccati:
      break;
  }
  return "riccati";
}

KktBackend ParseKktBackend(const std::string& name) {
  for (KktBackend b : {KktBackend::kDense, KktBackend::kSparse, KktBackend::kRiccati}) {
    if (name == KktBackendName(b)) return b;
  }
  throw OptionError("--kkt: unknown back end '" + name + "' (allowed: dense, sparse, riccati)");
}

const char* KktStatusName(KktStatus status) {
  switch (status) {
    case KktStatus::kOk:
      return "ok";
    case KktStatus::kSingular:
      return "singular KKT matrix";
    case KktStatus::kNonFinite:
      break;
  }
  return "non-finite KKT data or step";
}

void WindowStep::Resize(int horizon, int num_parameters) {
  dx.assign(horizon + 1, Eigen::Vector2d::Zero());
  du.assign(horizon, Eigen::Vector2d::Zero());
  drho = ParameterVector::Zero(num_parameters);
  lambda.clear();
}

std::unique_ptr<KktSolver> MakeKktSolver(KktBackend backend, int horizon, int num_parameters) {
  switch (backend) {
    case KktBackend::kDense:
      return internal::MakeDenseKktSolver(horizon, num_parameters);
    case KktBackend::kSparse:
      return internal::MakeSparseKktSolver(horizon, num_parameters);
    case KktBackend::kRiccati:
      break;
  }
  return internal::MakeRiccatiKktSolver(horizon, num_parameters);
}

}  // namespace longhaul
