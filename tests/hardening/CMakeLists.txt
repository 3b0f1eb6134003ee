# Issue 15: the inputs found to crash, and the writers' round trips.
longhaul_add_test(test_hardening
  SOURCES test_hardening.cc
  LIBS longhaul_prediction)
# Issue 25: outputs as one transaction, the horizon cut first, bounded curves, the information.
longhaul_add_test(test_issue25
  SOURCES test_issue25.cc
  LIBS longhaul_prediction longhaul_estimation)
