# The 750 V DC supply of the AALRT East-West line (Ayat-2 -> Tor-hailoch), for aalrt.supply.
# NOTHING in this file is in the thesis: AALRT's real substation positions, ratings and conductor
# resistances are not published there. Every value is ASSUMED, with the reasoning beside it, and
# each can be changed here or in code (aalrt.supply.Network).
# Positions are chainages from Ayat-2 along the forward direction (Table A.1 distances summed:
# Tor-hailoch is at 16,222 m). Units as the key says; aalrt converts to SI at load time.
# Sources of the few facts that are not assumed: the thesis (750 V DC overhead line); ERC 2014
# (18 traction substations, nine per line; 6-min design headway at opening, 3 min planned);
# 2024 service (20-25 min headway, 13-17 of 41 cars in use).
name: AALRT East-West 750 V DC (assumed)
nominal_voltage_v: 750            # section 1.1 of the thesis: 750 V DC overhead line (the one
                                  # supply value that is not assumed)
max_voltage_v: 900                # EN 50163, 750 V systems: U_max1, highest permanent voltage;
                                  # trains curtail regeneration to stay at or below it
min_voltage_v: 500                # EN 50163, 750 V systems: U_min1, lowest permanent voltage;
                                  # traction is flagged below it (trains then draw at most P/500 V)
conductors:
  # The default network model is "two-track": each track's catenary and its rails form one loop
  # (catenary + rails, equal and opposite currents), the two tracks joined (cross-bonded, both
  # positive and return) only at the substations. "single" is the older equivalent conductor of
  # both tracks in parallel everywhere; it underestimates line losses (a train on one track
  # cannot use the other track's copper between substations) and is kept as an option
  # (aalrt.supply.Network.aalrt(length_m, conductors="single")).
  model: two-track
  per_track:                      # "two-track": the values of ONE track
    catenary_ohm_per_km: 0.060    # ASSUMED: contact wire 120 mm2 Cu (0.153 ohm/km) + messenger
                                  # and feeders in parallel, ~0.06 ohm/km per track
    rail_ohm_per_km: 0.0175       # ASSUMED: 60 kg/m rail ~0.035 ohm/km each, two rails per track
                                  # in parallel -> 0.0175 ohm/km (rails of the two tracks bonded
                                  # only at the substations, like the catenaries)
  equivalent:                     # "single": both tracks paralleled and bonded everywhere
    catenary_ohm_per_km: 0.030    # ASSUMED: the two tracks' 0.06 ohm/km in parallel
    rail_ohm_per_km: 0.010        # ASSUMED: four rails, 0.035 / 4 ~ 0.009, rounded to 0.010
substation_defaults:
  no_load_voltage_v: 825          # ASSUMED: 12-pulse diode rectifier, no-load voltage 1.1 x 750 V
                                  # (typical of light-rail 750 V DC substations, 800-840 V)
  internal_resistance_ohm: 0.020  # ASSUMED: ~2.5 MW rectifier group with ~6 % regulation at its
                                  # rated ~3 kA (0.06 x 750 V / 3000 A = 0.015 ohm), plus cables
  rating_kw: 2500                 # ASSUMED: 2 x 1.25 MW rectifier groups (reported, never enforced)
# Nine substations, as the Ethiopian Railways Corporation reported for each of the two lines in
# 2014 (18 traction substations in all, nine per line). Their positions are not published: each
# is ASSUMED to sit at the station named (stations offer land and cable routes), both termini
# included, the other seven chosen among the 20 intermediate stations to make the spacing as even
# as the stations allow (the choice minimises both the largest gap and the sum of squared gaps):
# gaps 1.73-2.46 km, mean 2.03 km (nine sites over 16.2 km with both termini; "about 1.9 km" in
# the issue that asked for them). Each position is the chainage of its station (Table A.1).
substations:
  - {name: Ayat-2,                    position_m: 0}      # ASSUMED: at the terminus (depot end)
  - {name: CMC-2,                     position_m: 1797}   # ASSUMED
  - {name: Sahlite mihret church,     position_m: 4257}   # ASSUMED
  - {name: Mazoria/Traffic police HQ, position_m: 6620}   # ASSUMED
  - {name: Yordanos Hotel,            position_m: 9040}   # ASSUMED
  - {name: Meskel square-1,           position_m: 10922}  # ASSUMED
  - {name: Road Authority,            position_m: 12682}  # ASSUMED
  - {name: Lideta,                    position_m: 14412}  # ASSUMED
  - {name: Tor-hailoch,               position_m: 16222}  # ASSUMED: at the terminus
# Reference headways of the East-West line (for studies; nothing here reads them):
reference_headways_s:
  planned: 180                    # ERC's planned next step: 3 min
  design: 360                     # the design headway at opening (ERC): 6 min
  service_2024: [1200, 1500]      # 2024 service: 20-25 min, 13-17 of the 41 cars in use
# Options, off unless a study switches them on (aalrt.supply.Network.with_storage / reversible):
storage_defaults:                 # a wayside store (supercapacitor or Li-ion), per substation
  energy_kwh: 10                  # ASSUMED: a 2-3 t supercapacitor bank (~3-4 Wh/kg), the size
                                  # wayside stores on light rail come in (e.g. 5-20 kWh)
  power_kw: 1000                  # ASSUMED: ~1.3 kA at 750 V, two trains' regenerative peak
  round_trip_efficiency: 0.90     # ASSUMED: supercapacitor + DC/DC converter, 0.95 each way
  charge_voltage_v: 850           # ASSUMED: charges above 850 V (above the 825 V no-load voltage,
                                  # so only surplus regeneration charges it)
  discharge_voltage_v: 815        # ASSUMED: discharges below 815 V, just under the 825 V no-load
                                  # voltage, i.e. as soon as its own rectifier starts to deliver
                                  # (a lower threshold is rarely reached at a substation's node,
                                  # and a store that never empties only takes regen from trains)
reversible_defaults:              # an inverter beside the rectifier, returning energy to the grid
  on_voltage_v: 860               # ASSUMED: inverts above 860 V, so it takes only surplus regen
                                  # (above a store's 850 V: where both exist, the store first)
  internal_resistance_ohm: 0.020  # ASSUMED: as the rectifier
