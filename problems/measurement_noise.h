// Sensor noise of the measurement log: the standard deviations of Table 6.3, used both to
// construct noisy data (Section 6.1) and to weight the MHE objective (3.35).
#pragma once

namespace longhaul {

struct NoiseDeviations {
  double s = 7.0;          // position [m]
  double v = 0.5;          // speed [m/s]
  double tau = 40.0;       // wheel torque [Nm]
  double theta = 1.7e-3;   // road slope [rad]
};

}  // namespace longhaul
