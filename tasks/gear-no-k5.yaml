# The gear task without K5 (issue #6's ablation): K1-K4 only, so nothing rocks the gear about its axis.
# The teeth can then mesh only when the gear happens to arrive in phase, or when the tooth-end chamfers
# turn it; everything else is tasks/gear.yaml.
extends: gear.yaml
name: gear-no-k5
description: Gear onto a fixed shaft meshing with two fixed gears, without the rocking K5 (K1-K4).

stiffness:
  actions: [K1, K2, K3, K4]

oracle:
  alignment_action: null            # the oracle stays in K4 once on the shaft
