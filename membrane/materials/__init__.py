"""Material laws, one a file, and the registry every part of the package reads.

Material laws, one a file, and the registry every part of the package reads them from (law.py says
what a law supplies).
"""
from .law import (ALIASES, ECOFLEX_00_50_C1, ECOFLEX_00_50_C2, MATERIALS, FitSpace, Material,
                  law_factory, law_names)
from .mooney_rivlin import MooneyRivlin, NeoHookean
from .gent import Gent
from .yeoh import Yeoh
from .ogden import Ogden
from .spec import (material_from_mapping, material_from_metadata, material_toml,
                   parse_material, read_material_file)
from .stability import check_stable

__all__ = ["Material", "MooneyRivlin", "NeoHookean", "Gent", "Yeoh", "Ogden", "MATERIALS",
           "ALIASES", "FitSpace", "law_names", "law_factory", "parse_material",
           "read_material_file", "material_from_mapping", "material_toml",
           "material_from_metadata", "check_stable", "ECOFLEX_00_50_C1", "ECOFLEX_00_50_C2"]
