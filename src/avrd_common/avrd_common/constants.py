"""Constants of MCR-84-502 (INIPAR, DOCK) and the project's documented choices where the seed is silent.

Every value cites its source; ``(choice)`` marks a value the seed does not give (docs/seed-digest.md §8/§9).
"""
from __future__ import annotations

import math

# --- timing (DOCK, 400; docs/seed-digest.md §2) -------------------------------------------------------------
FLASH_DT = 1.0 / 30.0
"""Interval between lamp flashes: one video frame (DOCK raw ``0333333``)."""
FLASH_SEQUENCE = (2, 1, 3, 2)
"""Lamp imaged at each flash: centre, left, right, centre again (the 4th flash is the epoch)."""
MEASUREMENT_OFFSET = 3.0 * FLASH_DT
"""Time of the 4th flash (measurement epoch) after the first flash of a cycle: 0.1 s."""
COMMAND_OFFSET = 22.0 / 30.0
"""Thruster command change after the first flash: 0.7333 s (inferred so the cycle closes at 37/30 s)."""
CYCLE_DT = 37.0 / 30.0
"""Decision cycle, 1.2333 s (DOCK; the report's "approximately 1.2 s")."""
POST_COMMAND_DT = CYCLE_DT - COMMAND_OFFSET
"""New thrust acts for 0.5 s until the next cycle's first flash (DOCK step 17)."""
LENS_SWITCH_RANGE = 15.0
"""Long lens beyond 15 m estimated range, short lens inside (DOCK end, §III.C)."""

# --- orbit ------------------------------------------------------------------------------------
MU_EARTH = 3.986004418e14
R_EARTH = 6378137.0
ORBIT_ALTITUDE = 300e3
"""LDEF's 300 km circular orbit (§II)."""
MEAN_MOTION = math.sqrt(MU_EARTH / (R_EARTH + ORBIT_ALTITUDE) ** 3)
"""n ≈ 1.157e-3 rad/s (inference, docs/seed-digest.md §1)."""

# --- units (INIPAR) ---------------------------------------------------------------------------
DEG_H_TO_RAD_S = math.pi / (180.0 * 3600.0)
"""TUMRAT factor 4.848137E-6 (rad/s per deg/h)."""

# --- chase vehicle (INIPAR, docs/seed-digest.md §3.2) ------------------------------------------------------
EMPTY_MASS = 1800.0
"""MEMPTV, kg."""
INITIAL_FUEL = 200.0
"""(choice) Initial fuel load, kg; the seed's initial mass is unreadable (docs/seed-digest.md §3.1)."""
EMPTY_INERTIA_DIAG = (1055.0, 1905.0, 1905.0)
"""INERCV, kg·m², off-diagonal read as zero."""
FUEL_INERTIA_PER_KG_DIAG = (0.781, 0.706, 0.706)
"""FULDIS, m²: I = INERCV + FULDIS·(m − MEMPTV)."""
FUEL_PER_IMPULSE = 4.636e-4
"""AK, kg/(N·s): ṁ = −Σ AK·F (Isp ≈ 220 s)."""
AXIAL_THRUST = 360.0
"""F1(1), F1(14): fore/aft thrusters, N."""
SIDE_THRUST_PHASE3 = 160.0
"""F1(2..13), N (new system, 2.25:1)."""
SIDE_THRUST_PHASE2 = 45.0
"""Old system's 8:1 fore/aft to side ratio (§III.E): 360/8 N."""
THRUSTER_ARM = 0.75
"""AK3 magnitude (raw ``75``): lever arm of the side thrusters, m."""

N_THRUSTERS = 14
"""F1(14), AK2(3,14), AK3(3,14): the chase has 14 thrusters (2 axial, 12 side; docs/seed-digest.md §3.3)."""

# --- target (INIPAR ININV) --------------------------------------------------------------------
TARGET_INERTIA_DIAG = (1.0 / 4.5e-5, 1.0 / 3.56e-5, 1.0 / 3.56e-5)
"""LDEF inertia from ININV = diag(4.5E-5, 3.56E-5, 3.56E-5), kg·m²."""
TARGET_MASS = 9700.0
"""(choice) LDEF mass, kg (only used for display; the target is not pushed by the chase)."""

# --- docking ----------------------------------------------------------------------------------
DOCKING_RADIUS = 0.4
"""(choice) DOKRAD (raw ``DDMR=4``): fixture tips within 0.4 m count as docked."""
TIME_LIMIT = 280.0
"""Runs stopped at 280 s in Table IV-2."""
