"""Gas physics that supplies conditions to the entry simulation (issue 6).

* :mod:`sim.gas.lighthill`: Lighthill's ideal dissociating gas (third note) and a perfect gas
* :mod:`sim.gas.shock`: the Rankine-Hugoniot jump for either
* :mod:`sim.gas.cone`: Taylor-Maccoll cone flow in the note's form (Eqs 4-6)
* :mod:`sim.gas.magnetic`: the magnetic field in a stagnation-point flow (first note)
"""
