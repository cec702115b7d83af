"""Search and track in orbit: range-bearing measurements, a vectorised unscented Kalman
filter on planar Keplerian dynamics, initial orbits, association and look allocation
(Wang (2011) chapter 6 applied to SSA, its chapter-7 future work; docs/tracking.md)."""
