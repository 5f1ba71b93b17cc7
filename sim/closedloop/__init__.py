"""The closed loop: plant, IMU and flight software tick by tick (:mod:`.loop`), one
flight prepared and run (:mod:`.flight`), scenario files (:mod:`.scenario`) and the
fault scenarios (docs/flight_software.md) with their oracles (:mod:`.fault_scenarios`)."""
