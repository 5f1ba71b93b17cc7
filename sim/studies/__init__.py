"""Studies built on the physics: the second note's tables and figures (:mod:`.paper`)
and the 6-DOF angle-of-attack study (:mod:`.aoa_study`)."""
