# Issue 15: the inputs found to crash, and the writers' round trips.
longhaul_add_test(test_hardening
  SOURCES test_hardening.cc
  LIBS longhaul_prediction)
