// The truck parameters an estimator can estimate, ρ ⊆ {m, C_roll, CdAf, W} (Chapter 3; the mass m
// added by issue 21), and the parsing of the lists that name them on the command line.
//
// Scaling of the mass. m ≈ 4·10⁴ kg sits next to C_roll ≈ 5·10⁻³, and ∂v̇/∂m is ≈ 10⁻⁶ of
// ∂v̇/∂C_roll: in kilograms the window's Hessian, the filters' covariances and the arrival weight
// q_A would span twelve decades (q_A = 0.5 on kg⁻² would pin m to within 1.4 kg). Every estimator
// therefore carries m in the unit kMassUnit = 10⁴ kg inside its numerics (the window's ρ, the
// arrival, the filters' state): ρ_m = m / kMassUnit ≈ 4, of the order of CdAf and W, and its column
// of ∂F/∂ρ of the order of theirs. Everything a user reads or writes is in kilograms (--init, the
// estimates, std_m, cov_m_*, --random-walk m in kg/√s, the truth) but the arrival weight, which
// weighs the window's variable: q_A of m is per (10⁴ kg)², so the default 0.5 is a prior σ of
// 14 t. WindowUnit() is the factor; ToWindowUnits/ToPhysicalUnits convert.
#pragma once

#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "models/truck.h"

namespace longhaul {

enum class TruckParameter {
  kMass,               // m [kg] (in the window: m / kMassUnit)
  kRollingResistance,  // C_roll [-]
  kDragArea,           // CdAf = C_d·A_f [m²]
  kWind,               // W [m/s]
};

// The command-line name: "m", "C_roll", "CdAf", "W" (the truck file's keys).
const char* ParameterName(TruckParameter parameter);

// Every parameter, in the order above, and their names.
inline constexpr TruckParameter kAllTruckParameters[] = {
    TruckParameter::kMass, TruckParameter::kRollingResistance, TruckParameter::kDragArea,
    TruckParameter::kWind};
std::vector<std::string> AllParameterNames();

// The unit of the mass inside every estimator's numerics (see above) [kg].
inline constexpr double kMassUnit = 1.0e4;
// How many physical units one window unit of `parameter` is: kMassUnit for m, 1 for the others.
inline constexpr double WindowUnit(TruckParameter parameter) {
  return parameter == TruckParameter::kMass ? kMassUnit : 1.0;
}

// The field of the truck's parameters that `parameter` names.
template <typename T>
T& ParameterField(models::BasicTruckParams<T>& truck, TruckParameter parameter) {
  switch (parameter) {
    case TruckParameter::kMass:
      return truck.m;
    case TruckParameter::kRollingResistance:
      return truck.C_roll;
    case TruckParameter::kDragArea:
      return truck.CdAf;
    case TruckParameter::kWind:
      break;
  }
  return truck.W;
}
template <typename T>
const T& ParameterField(const models::BasicTruckParams<T>& truck, TruckParameter parameter) {
  return ParameterField(const_cast<models::BasicTruckParams<T>&>(truck), parameter);
}

// The parameter's unit for axes and tables: "kg" (m), "-" (C_roll), "m^2" (CdAf), "m/s" (W).
const char* ParameterUnit(TruckParameter parameter);

// "cov_<a>_<b>": the column of the covariance of parameters a and b in an estimates CSV (and the
// key in a summary), written for a ≤ b in the order of --estimate (docs/formats.md).
std::string CovarianceColumnName(TruckParameter a, TruckParameter b);

// "m,C_roll,CdAf" → {kMass, kRollingResistance, kDragArea}, in the order given. Throws OptionError
// on an empty list, an unknown name (listing the allowed ones) or a name given twice.
std::vector<TruckParameter> ParseParameterList(std::string_view list);

// "NAME=VAL,NAME=VAL" → {NAME: VAL}. `allowed` lists the names; throws OptionError naming the
// offending item on a missing '=', an unknown name, a value that is not a finite number, or a
// name given twice. `what` names the option in messages (e.g. "--init").
std::map<std::string, double> ParseNamedValues(std::string_view list,
                                               const std::vector<std::string>& allowed,
                                               const std::string& what);

}  // namespace longhaul
