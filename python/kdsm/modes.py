"""The lists of choices every layer shares (scene files, the command, the run driver, the
engine orchestration), kept once here."""

#: Hair models (docs/design.md §3.4–3.6): the KDSM carries the hair; individual mass-spring
#: hairs target the skinned KDSM; the hair is hardbound to a dynamic KDSM; individual hairs
#: target the hair of the dynamic KDSM.
HAIR_MODES = ("kinematic", "strands", "dynamic-mesh", "dynamic-mesh+strands")
#: The hair modes that simulate (sequential in time).
DYNAMIC_MODES = HAIR_MODES[1:]
#: The hair modes that simulate individual hairs (those [[colliders]] act on).
STRAND_MODES = ("strands", "dynamic-mesh+strands")
#: The hair modes of a hair-in-water run (its strands are activated and dragged by the water).
COUPLED_MODES = HAIR_MODES
#: Pushout against the exact deformed body, or by the body's distance carried by the KDSM.
PUSHOUTS = ("exact", "kdsm")
