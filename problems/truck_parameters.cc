#include "problems/truck_parameters.h"

#include <cmath>
#include <cstdlib>

#include "formats/errors.h"

namespace longhaul {
namespace {

std::string Trim(std::string_view text) {
  const auto first = text.find_first_not_of(" \t");
  if (first == std::string_view::npos) return "";
  const auto last = text.find_last_not_of(" \t");
  return std::string(text.substr(first, last - first + 1));
}

std::vector<std::string> SplitCommas(std::string_view list) {
  std::vector<std::string> items;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = list.find(',', start);
    items.push_back(Trim(list.substr(start, comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return items;
}

std::string JoinAllowed(const std::vector<std::string>& names) {
  std::string joined;
  for (const std::string& name : names) joined += (joined.empty() ? "" : ", ") + name;
  return joined;
}

}  // namespace

const char* ParameterName(TruckParameter parameter) {
  switch (parameter) {
    case TruckParameter::kMass:
      return "m";
    case TruckParameter::kRollingResistance:
      return "C_roll";
    case TruckParameter::kDragArea:
      return "CdAf";
    case TruckParameter::kWind:
      break;
  }
  return "W";
}

const char* ParameterUnit(TruckParameter parameter) {
  switch (parameter) {
    case TruckParameter::kMass:
      return "kg";
    case TruckParameter::kRollingResistance:
      return "-";
    case TruckParameter::kDragArea:
      return "m^2";
    case TruckParameter::kWind:
      break;
  }
  return "m/s";
}

std::string CovarianceColumnName(TruckParameter a, TruckParameter b) {
  return std::string("cov_") + ParameterName(a) + "_" + ParameterName(b);
}

std::vector<std::string> AllParameterNames() {
  std::vector<std::string> names;
  for (TruckParameter p : kAllTruckParameters) names.push_back(ParameterName(p));
  return names;
}

std::vector<TruckParameter> ParseParameterList(std::string_view list) {
  const std::vector<std::string> allowed = AllParameterNames();
  if (Trim(list).empty()) {
    throw OptionError("--estimate is empty: name at least one of " + JoinAllowed(allowed));
  }
  std::vector<TruckParameter> parameters;
  for (const std::string& item : SplitCommas(list)) {
    bool found = false;
    for (TruckParameter p : kAllTruckParameters) {
      if (item == ParameterName(p)) {
        for (TruckParameter q : parameters) {
          if (q == p) throw OptionError("--estimate names '" + item + "' twice");
        }
        parameters.push_back(p);
        found = true;
      }
    }
    if (!found) {
      throw OptionError("--estimate: unknown parameter '" + item +
                        "' (allowed: " + JoinAllowed(allowed) + ")");
    }
  }
  return parameters;
}

std::map<std::string, double> ParseNamedValues(std::string_view list,
                                               const std::vector<std::string>& allowed,
                                               const std::string& what) {
  std::map<std::string, double> values;
  if (Trim(list).empty()) return values;
  for (const std::string& item : SplitCommas(list)) {
    const std::size_t equals = item.find('=');
    if (equals == std::string::npos) {
      throw OptionError(what + ": '" + item + "' is not NAME=VALUE");
    }
    const std::string name = Trim(std::string_view(item).substr(0, equals));
    const std::string text = Trim(std::string_view(item).substr(equals + 1));
    bool known = false;
    for (const std::string& a : allowed) known = known || a == name;
    if (!known) {
      throw OptionError(what + ": unknown name '" + name + "' (allowed: " + JoinAllowed(allowed) +
                        ")");
    }
    char* end = nullptr;
    const double value = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || !std::isfinite(value)) {
      throw OptionError(what + ": the value of " + name + ", '" + text +
                        "', is not a finite number");
    }
    if (!values.emplace(name, value).second) {
      throw OptionError(what + ": '" + name + "' is given twice");
    }
  }
  return values;
}

}  // namespace longhaul
