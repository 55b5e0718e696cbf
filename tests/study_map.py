"""The small stability map of the study tests (tests/studies): 3 tank positions (each its own
airship) x 3 fuel fractions; the empty tank and the mid and aft tanks cannot be trimmed at
15 m/s, so failed rows are part of the table."""

MAP = {
    "job": "modes",
    "title": "test map",
    "modes": {"airspeed": 15.0, "flight_path_angle": 0.0, "free": ["T_main", "delta_e"]},
    "grid": {"tank.x": [0.95, 0.0, -0.6], "fuel_fraction": [1.0, 0.5, 0.0]},
}
#: Its number of cases.
N = 9
