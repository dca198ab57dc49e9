trajopt_test(sco_test SOURCES optimizer_test.cc DEPS trajopt_sco)
