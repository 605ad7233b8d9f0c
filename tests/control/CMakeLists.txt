corral_add_test(control geometry)
corral_add_test(control closure)
corral_add_test(control oracle)
