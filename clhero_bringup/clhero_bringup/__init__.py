"""Bring-up of the CLHeRo: profiles, launch files and the clhero_bringup executable."""
