"""Measurements of steady states, power-law fits, the scaling predictions of
§4 and the identification of membrane moduli."""
