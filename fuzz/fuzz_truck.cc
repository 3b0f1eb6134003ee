// Fuzz target: the truck and powertrain JSON reader (formats/truck_file.h,
// formats/powertrain_file.h) and the writers' round trip. Built twice: as is (a whole truck
// file) and with LONGHAUL_FUZZ_POWERTRAIN, which wraps the input as {"powertrain": INPUT} so the
// fuzzer works inside the powertrain's object.
#include <cstddef>
#include <cstdint>
#include <string>

#include "formats/powertrain_file.h"
#include "formats/truck_file.h"
#include "fuzz/fuzz_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace longhaul;
#ifdef LONGHAUL_FUZZ_POWERTRAIN
  const std::string text = "{\"powertrain\": " + std::string(fuzz::AsText(data, size)) + "\n}";
#else
  const std::string text(fuzz::AsText(data, size));
#endif
  PlantTruck plant;
  if (!fuzz::AcceptsOrRefuses([&] { plant = ParsePlantTruck(text, fuzz::kSource); })) return 0;
  TruckFile written = plant.truck;
  written.powertrain = nlohmann::json::parse(FormatPowertrain(plant.powertrain).dump());
  PlantTruck back;
  if (!fuzz::AcceptsOrRefuses(
          [&] { back = ParsePlantTruck(FormatTruck(written), fuzz::kSource); })) {
    fuzz::Fail("the truck's own JSON is refused by its reader");
  }
  const models::TruckParams& a = plant.truck.params;
  const models::TruckParams& b = back.truck.params;
  fuzz::CheckSameBits({a.m, a.J_wheel, a.r_wheel, a.CdAf, a.C_roll, a.rho_a, a.g, a.W},
                      {b.m, b.J_wheel, b.r_wheel, b.CdAf, b.C_roll, b.rho_a, b.g, b.W}, "truck");
  fuzz::Check(back.truck.description == plant.truck.description, "description changed");
  fuzz::Check(FormatPowertrain(back.powertrain).dump() == FormatPowertrain(plant.powertrain).dump(),
              "powertrain changed in the round trip");
  return 0;
}
