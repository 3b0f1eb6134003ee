longhaul_add_test(test_kkt SOURCES test_kkt.cc LIBS longhaul_estimation)
longhaul_add_test(test_sqp SOURCES test_sqp.cc LIBS longhaul_estimation)
longhaul_add_test(test_mhe SOURCES test_mhe.cc LIBS longhaul_estimation)
longhaul_add_test(test_driver_fit SOURCES test_driver_fit.cc LIBS longhaul_estimation)
