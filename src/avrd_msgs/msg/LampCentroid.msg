# One flash's lamp image. u, v: focal-plane coordinates (m), u = -f r2/r1, v = +f r3/r1 (eq [36]-[38]).
builtin_interfaces/Time stamp
uint8 lamp
bool valid
float64 u
float64 v
float64 col        # pixel column, sub-pixel
float64 row        # pixel row, sub-pixel
float64 intensity
string reason      # why invalid ("no blob", "several blobs", "saturated", "out of view", ...)
