"""Charging stations of a city: points where a drone can recharge between deliveries."""
