"""Robot descriptions shipped with kr16kin (installed as the package ``kr16kin.urdf``)."""
