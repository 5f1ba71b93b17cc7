"""JSBSim as a second, independent plant (:mod:`.plant`) and the 3-DOF cross-check
against it (:mod:`.crosscheck`): the only package that sees ft, slug and psf."""
