//! Test doubles and helpers for the coupling tests.
