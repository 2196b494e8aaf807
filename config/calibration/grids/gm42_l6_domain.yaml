# Running domain of the GM 4.2 L six on the test cell (issue 11), as a box for random points:
# `rgf rtmodel map --grid THIS --heldout N --seed S` draws N uniform points inside it.
# Engineering choices (EC):
#  - speed 1000-3000 rpm;
#  - intake advance 0-90 deg and exhaust retard 0-100 deg: the phaser authority of the engine
#    file on the EIVC / standard cams (config/engines/gm42_l6.yaml) in the directions these cams
#    run (intake retard beyond park and exhaust advance are used only by the NVO cases, on other
#    cams);
#  - P_int 0.30-0.99 bar (lowest running MAP of a fired SI engine at these cams to WOT);
#  - P_exh requested 1.00-1.10 bar (the test cell reaches at least its open exhaust's back
#    pressure, about 1.00-1.09 bar; the achieved pressure is what is fitted and evaluated).
# Points where the test cell does not converge or makes no positive NMEP do not count.
engine: gm42_l6
rpm: [1000, 3000]                      # rev/min
intake_phase_deg: [0, 90]              # intake cam advance from park, crank deg
exhaust_phase_deg: [0, 100]            # exhaust cam retard from park, crank deg
p_int_bar: [0.30, 0.99]                # intake (manifold) pressure, bar
p_exh_bar: [1.00, 1.10]                # requested exhaust pressure, bar
