// The truck parameters an estimator can estimate, ρ ⊆ {C_roll, CdAf, W} (Chapter 3), and the
// parsing of the lists that name them on the command line.
#pragma once

#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "models/truck.h"

namespace longhaul {

enum class TruckParameter {
  kRollingResistance,  // C_roll [-]
  kDragArea,           // CdAf = C_d·A_f [m²]
  kWind,               // W [m/s]
};

// The command-line name: "C_roll", "CdAf", "W".
const char* ParameterName(TruckParameter parameter);

// The field of the truck's parameters that `parameter` names.
template <typename T>
T& ParameterField(models::BasicTruckParams<T>& truck, TruckParameter parameter) {
  switch (parameter) {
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

// The parameter's unit for axes and tables: "-" (C_roll), "m^2" (CdAf), "m/s" (W).
const char* ParameterUnit(TruckParameter parameter);

// "cov_<a>_<b>": the column of the covariance of parameters a and b in an estimates CSV (and the
// key in a summary), written for a ≤ b in the order of --estimate (docs/formats.md).
std::string CovarianceColumnName(TruckParameter a, TruckParameter b);

// "C_roll,CdAf" → {kRollingResistance, kDragArea}, in the order given. Throws OptionError on an
// empty list, an unknown name (listing the allowed ones) or a name given twice.
std::vector<TruckParameter> ParseParameterList(std::string_view list);

// "NAME=VAL,NAME=VAL" → {NAME: VAL}. `allowed` lists the names; throws OptionError naming the
// offending item on a missing '=', an unknown name, a value that is not a finite number, or a
// name given twice. `what` names the option in messages (e.g. "--init").
std::map<std::string, double> ParseNamedValues(std::string_view list,
                                               const std::vector<std::string>& allowed,
                                               const std::string& what);

}  // namespace longhaul
