// Can the data support the estimate? The final covariance P of the parameters ρ against the
// prior's, P_0 = diag(1/q_A) (the arrival weights of the first window, (3.13): the prior term
// Σ_j q_A,j (ρ_j − ρ̄_j)² is the information q_A,j on ρ_j). With S = diag(√q_A) the smallest
// eigenvalue of the whitened information,
//
//   λ = λ_min(P_0^{1/2} P⁻¹ P_0^{1/2}) = 1 / λ_max(S P S),
//
// is how many times the prior's information the estimate holds in its least informed direction
// (u, the eigenvector of S P S for λ_max, in units of the prior's deviations). λ ≈ 1 means the log
// added nothing there: the estimate along u is the prior's, whatever its σ says. A constant-speed
// log is the case in point: a constant force mgC_roll + ½ρ_a CdAf (v − W)² informs one combination
// of C_roll, CdAf and W and leaves the other two at the prior (docs/method.md).
#pragma once

#include <string>
#include <vector>

#include "problems/mhe_window.h"

namespace longhaul {

struct InformationCheck {
  bool computed = false;      // false: P not finite or not positive definite, or some q_A = 0
  double over_prior = 0.0;    // λ above (≥ 1 up to round-off where P includes the prior)
  ParameterVector direction;  // u: the least informed direction, in prior deviations
};

// λ and its direction from the final covariance and the arrival weights q_A (both in the order of
// the estimated parameters).
InformationCheck CheckInformation(const ParameterMatrix& covariance,
                                  const ParameterVector& prior_weight);

// A warning where λ < `minimum` (the estimate's deviation along the direction is then more than
// 1/√minimum of the prior's; with 2: the log added less information there than the prior had),
// naming the direction by the parameters' names; none otherwise. (W on the thesis's 600 s of
// rich data: λ = 1.3, its σ 1.18 m/s against the prior's 1.41: the warning is true there too.)
std::vector<std::string> InformationWarnings(const InformationCheck& check,
                                             const std::vector<std::string>& names,
                                             double minimum = 2.0);

}  // namespace longhaul
