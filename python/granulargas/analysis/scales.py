"""The sizes of the project's own runs, by scale: the validation documents (``granulargas
validate dsmc|edmd|clustering|laws``: :data:`DSMC_VALIDATION`, :data:`EDMD_VALIDATION`,
:data:`CLUSTERING`, :data:`LAWS_VALIDATION`) and the reproduction report (:data:`REPORT`,
:data:`SONINE_REPORT`, :data:`LAWS_REPORT`, :data:`CLUSTERING`, :data:`DRIVEN`,
:data:`MIXTURES`). One table per document, all in this file.

The scales:

* ``small``: the smallest sizes at which every comparison still means something (a few
  thousand particles, a few runs); what the tests and CI run. The report at this scale takes
  seconds to a minute or two, each validation document a minute or two.
* ``default`` (the report only): sizes whose statistics resolve the paper's curves, within
  about ten minutes on two cores (about 5½ minutes, 2½ of them the clustering part).
* ``full``: publication statistics, the sizes of ``docs/validation.md``: on the 2-core
  machine, ``validate dsmc`` about 10 minutes, ``validate edmd`` about 18 minutes of one core,
  ``validate laws`` about 2 minutes, ``validate clustering`` about 47 minutes (its critical
  path the viscoelastic run of N = 10⁶ on one core); the report at this scale, hours.

Layer 4 (analysis): plain data, imports nothing.
"""

#: DSMC validation: (particles, ensemble members) of the constant-ε (``haff``) and the
#: viscoelastic (``visco``) runs, and the last time of the latter (τ_c(0)). ``full`` takes
#: about 10 minutes on two cores.
DSMC_VALIDATION = {
    "small": {"haff": (5_000, 16), "visco": (5_000, 16), "t_max": 1e4},
    "full": {"haff": (500_000, 8), "visco": (200_000, 8), "t_max": 1e6},
}


#: EDMD validation. ``elastic``: (particles, members, collisions per particle measured);
#: ``haff``: runs of (particles, members, collisions per particle) at ε = 0.9, a box below and
#: (full) one above the shear instability's L_c ≈ 57 σ
#: (:func:`granulargas.theory.dense.shear_mode`); ``visco``: (particles, members, t_max) for
#: each δ of ``visco_deltas``; ``dsmc``: the DSMC references (particles, members). ``small``
#: takes about two minutes on one core, ``full`` about 18.
EDMD_VALIDATION = {
    "small": {
        "elastic": (2_000, 16, 200.0),
        "haff": ((10_000, 16, 200.0),),
        "visco": (5_000, 16, 1e4),
        "visco_deltas": (0.1,),
        "dsmc": (50_000, 8),
    },
    "full": {
        "elastic": (10_000, 16, 200.0),
        "haff": ((10_000, 64, 200.0), (50_000, 8, 150.0)),
        "visco": (20_000, 16, 1e5),
        "visco_deltas": (0.1, 0.05),
        "dsmc": (200_000, 8),
    },
}


#: The report, per scale. dsmc: (particles, members, t_max) of the viscoelastic runs at each δ;
#: edmd_visco: (particles, members, t_max, deltas); edmd_haff: (particles, members,
#: collisions per particle) at ε = 0.9; ref: DSMC (particles, members) beside EDMD.
REPORT = {
    "small": {
        "dsmc": (4_000, 4, 1e3),
        "edmd_visco": (1_000, 4, 1e3, (0.1,)),
        "edmd_haff": (1_000, 4, 50.0),
        "ref": (10_000, 4),
    },
    "default": {
        "dsmc": (50_000, 8, 1e5),
        "edmd_visco": (5_000, 8, 1e4, (0.1, 0.05)),
        "edmd_haff": (5_000, 8, 200.0),
        "ref": (50_000, 8),
    },
    "full": {
        "dsmc": (200_000, 8, 1e6),
        "edmd_visco": (20_000, 16, 1e5, (0.1, 0.05)),
        "edmd_haff": (10_000, 64, 200.0),
        "ref": (200_000, 8),
    },
}


#: ``granulargas validate laws``, per scale: DSMC (particles, runs, collisions per particle) of
#: the power law and the table, EDMD (particles, runs, collisions per particle) against DSMC,
#: and the DSMC of a table sampled from the viscoelastic law (particles, runs, t_max). About
#: a minute (``small``) and two minutes (``full``) on two cores.
LAWS_VALIDATION = {
    "small": {"dsmc": (5_000, 8, 20.0), "edmd": (2_000, 8, 10.0), "sampled": (5_000, 8, 200.0)},
    "full": {"dsmc": (200_000, 16, 80.0), "edmd": (20_000, 16, 40.0),
             "sampled": (100_000, 8, 1e4)},
}  # fmt: skip

#: The report's section on other restitution laws, per scale: ``dsmc``: (particles, members,
#: collisions per particle) of each law's DSMC run; ``points``: its output times.
LAWS_REPORT = {
    "small": {"dsmc": (4_000, 4, 20.0), "points": 16},
    "default": {"dsmc": (50_000, 8, 80.0), "points": 32},
    "full": {"dsmc": (200_000, 8, 80.0), "points": 40},
}


#: The report's section on the Sonine expansion beyond a2, per scale: ``haff``: (particles,
#: members, collisions per particle) of the constant-ε runs at each ε of ``epsilons``; the
#: viscoelastic runs of the δ′ collapse reuse the report's DSMC runs (:data:`REPORT` ``dsmc``)
#: and add ``extra_deltas``; ``grid``: points of the theory's ε curves; ``msd_grid``: points
#: of the integration of the theories' ⟨Δr²⟩; ``max_order``: the highest Sonine order shown.
_SONINE_DEFAULT = {
    "haff": (50_000, 8, 80.0),
    "epsilons": (0.95, 0.9, 0.8, 0.7, 0.6, 0.5),
    "extra_deltas": (0.2, 0.3),
    "grid": 70,
    "msd_grid": 1001,
    "max_order": 5,
}
#: The sizes of the report's Sonine section, per scale (the entries are described with the
#: default scale's table just above in the source).
SONINE_REPORT = {
    "small": {
        "haff": (4_000, 4, 40.0),
        "epsilons": (0.9, 0.5),
        "extra_deltas": (),
        "grid": 25,
        "msd_grid": 301,
        "max_order": 4,
    },
    "default": _SONINE_DEFAULT,
    "full": {**_SONINE_DEFAULT, "haff": (500_000, 8, 80.0), "msd_grid": 2001},
}


#: The clustering study (``granulargas validate clustering`` and the report's part
#: ``clustering``), per scale: ``n`` particles at ``packing_fraction`` in ``ensemble`` runs of
#: each system of ``epsilons`` (constant ε and the matched viscoelastic gas), to the time at
#: which the homogeneous gas would have reached ``until`` (per kind: ("tau_T", 𝒯 = T0/T) or
#: ("collisions", 𝒩); Haff's law or the viscoelastic zero order), observed at ``points``
#: times; ``big``: the overrides (``n``, ``ensemble``, ``epsilons``, ``until``) of more runs of
#: those systems in a larger box (None: none); ``boxes``: the box sizes of the check of the
#: linear theory, in units of the shear mode's critical length, with their (ensemble,
#: collisions per particle).
_CLUSTERING_DEFAULT = {
    "n": 20_000,
    "packing_fraction": 0.2,
    "ensemble": 8,
    "epsilons": (0.9, 0.8),
    "until": {"constant": ("tau_T", 1e6), "viscoelastic": ("collisions", 400.0)},
    "points": 40,
    "big": None,
    "boxes": ((0.8, 1.25), 16, 120.0),
}
#: The full scale's runs of N = 10⁶ (L = 138σ at φ = 0.2), one per system, longer than the
#: study's. In this box the linear theory has the viscoelastic heat mode stable again only at
#: 𝒩 ≈ 2 000 of the homogeneous gas. At the zero order's 𝒩 = 400 (which the clustered gas,
#: colliding more often, passes at 𝒩 ≈ 1 040) the excess of its count variance is still at
#: 60 % of the peak's and falling (docs/validation.md §7.4); 520 of the zero order, ≈ 4.8
#: times that time (𝒩 ≈ 1 400 at the late rate), reaches the dissolution of the clusters
#: within the hour (about 47 minutes of one core), the end of the transient (𝒩 ≈ 2 100 to
#: 2 900) does not. The constant-ε gas runs to Haff's 𝒯 = 10⁸, ten times the time of
#: 𝒯 = 10⁶ (𝒩 ≈ 185), where its clusters are still growing.
_CLUSTERING_BIG = {
    "n": 1_000_000,
    "ensemble": 1,
    "epsilons": (0.8,),
    "until": {"constant": ("tau_T", 1e8), "viscoelastic": ("collisions", 520.0)},
}
#: The sizes of the clustering study, per scale (the entries are described with the default
#: scale's table above in the source; ``full`` adds the runs of N = 10⁶ in ``big``).
CLUSTERING = {
    "small": {
        **_CLUSTERING_DEFAULT,
        "n": 5_000,
        "ensemble": 3,
        "epsilons": (0.8,),
        "until": {"constant": ("tau_T", 1e6), "viscoelastic": ("collisions", 200.0)},
        "points": 24,
        "boxes": ((0.8, 1.25), 8, 80.0),
    },
    "default": _CLUSTERING_DEFAULT,
    "full": {**_CLUSTERING_DEFAULT, "n": 100_000, "points": 48, "big": _CLUSTERING_BIG},
}

#: The report's section on driven gases (constant ε = ``epsilon`` under white noise), per
#: scale: ``approach``: (particles, members) of the runs from a cold and a hot start to the
#: steady state; ``mpemba``: (particles, members) of each of the two Mpemba ensembles;
#: ``kovacs``: (particles, members) of the Kovacs protocol, whose members are held in memory
#: together (they are switched in step: about 30 MB each at 2·10⁵ particles, so ``full`` needs
#: about 6 GB; the validation's run of the same size resolves the hump at 4.7σ). ``default``
#: takes about a minute on two cores.
DRIVEN = {
    "small": {"epsilon": 0.3, "approach": (5_000, 3), "mpemba": (10_000, 8),
              "kovacs": (10_000, 8)},
    "default": {"epsilon": 0.3, "approach": (50_000, 4), "mpemba": (100_000, 24),
                "kovacs": (100_000, 60)},
    "full": {"epsilon": 0.3, "approach": (100_000, 8), "mpemba": (200_000, 64),
             "kovacs": (200_000, 200)},
}  # fmt: skip


#: The mixtures (report part ``mixtures``, :mod:`granulargas.analysis.mixture_validation`'s
#: runs): (particles, members) of each constant-α case, of the viscoelastic binary and of the
#: EDMD binary. The
#: validation document's sizes are :data:`granulargas.analysis.mixture_validation.SIZES`.
MIXTURES = {
    "small": {"constant": (10_000, 4), "viscoelastic": (10_000, 4), "edmd": (3_000, 4)},
    "default": {"constant": (100_000, 4), "viscoelastic": (50_000, 4), "edmd": (20_000, 4)},
    "full": {"constant": (400_000, 8), "viscoelastic": (200_000, 8), "edmd": (50_000, 16)},
}
