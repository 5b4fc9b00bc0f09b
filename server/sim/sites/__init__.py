"""Procedural, seeded terrain sites (paper IV, Fig. 4) and small synthetic test scenarios.

Public API: ``generate_site``, ``heightfield_mesh``, ``save_site_mesh``, ``load_site_mesh``;
``server.sim.sites.scenarios`` holds ``flat_site``, ``step_site``, ``undercut_site`` and
``nodule_field_site``.
"""

from server.sim.sites.generate import generate_site
from server.sim.sites.heightfield import heightfield_mesh
from server.sim.sites.mesh_io import load_site_mesh, save_site_mesh

__all__ = ["generate_site", "heightfield_mesh", "load_site_mesh", "save_site_mesh"]
