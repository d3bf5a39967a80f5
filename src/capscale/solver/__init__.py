"""The boundary-element solver: geometry, membrane laws, Stokes integrals and
the steady-state driver."""
