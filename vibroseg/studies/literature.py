"""What the stored literature says about each study's question, quoted qualitatively with
the address each page was read at (the README's last section, vibroseg.studies.publish)."""

from __future__ import annotations

PUBMED_HQL = "https://pubmed.ncbi.nlm.nih.gov/11327986/"


PUBMED_BREU = "https://pubmed.ncbi.nlm.nih.gov/12570618/"


NOT_FOUND_SW = (
    "Shishodia & Wassgren (2001) could not be found among the stored pages (searched by "
    "authors, by title words and by topic: vibrofluidized bed, intruder, buoyant force), "
    "so it is not compared here."
)


LITERATURE: dict[str, list[str]] = {
    "density": [
        "Hong, Quinn & Luding (Phys. Rev. Lett. 86, 3423, 2001; abstract at "
        f"{PUBMED_HQL}) present a theory for the crossover from the Brazil-nut effect "
        "(larger spheres rise) to its reverse, based on a competition between percolation "
        "and the condensation of hard spheres; they determine the crossover condition and "
        "compare it with molecular dynamics in 2D and 3D. A crossover with the intruder's "
        "mass is what the runs here look for, but their bed holds one intruder, not a "
        "binary mixture, so the condition itself is not tested.",
        f"Breu et al. (Phys. Rev. Lett. 90, 014302, 2003; {PUBMED_BREU}) observe in "
        "experiments on shaken binary mixtures the transition from the Brazil-nut effect "
        "to its reverse, and find that the direction of demixing depends sensitively on "
        "the excitation: at a given mass density ratio one can switch between both. The "
        "runs here shake at one excitation (the paper's Gamma = 24.4, 29.85 Hz).",
        "Alam, Trujillo & Herrmann (J. Stat. Phys. 124, 587, 2006; "
        "https://ar5iv.labs.arxiv.org/html/0802.0063), from kinetic theory of a dissipative "
        "binary mixture with an intruder in the tracer limit, find threshold density "
        "ratios: above one a lighter intruder sinks (reverse buoyancy), above a second it "
        "rises again, and the rise time can vary non-monotonically with the density "
        "ratio, slowest at a threshold ratio.",
        'Trujillo & Herrmann ("A note on the upward and downward intruder segregation in '
        'granular media", 2002; abstract at http://www.oalib.com/paper/3435201) propose, in '
        "a hydrodynamic model of a vibrated bed, a buoyant force on the intruder from the "
        "difference of densities between regions of the bed; the analytic segregation "
        "velocity changes sign from upward to downward with the intruder's size and density. "
        "A sign change of the intruder's motion along the density axis is what the floor and "
        "top starts here look for; their model's threshold is not computed for this bed.",
        "Gutierrez et al. (cond-mat/0211116, https://tomesphere.com/paper/cond-mat/0211116) "
        "report reverse buoyancy for a large sphere in a deep vibrated bed (heavy objects "
        "rise, light ones sink) and a one-dimensional model of buoyancy and frictional "
        "drag for the rise and sink speeds.",
        NOT_FOUND_SW,
    ],
    "gamma": [
        f"Breu et al. (Phys. Rev. Lett. 90, 014302, 2003; {PUBMED_BREU}) report that the "
        "direction of demixing depends sensitively on the external excitation; Hong, "
        f"Quinn & Luding (Phys. Rev. Lett. 86, 3423, 2001; {PUBMED_HQL}) describe the "
        "crossover as a competition between percolation and condensation. Both make how "
        "the bed is shaken matter, not only the size ratio; neither gives a threshold for "
        "this bed.",
        "Ansari & Alam (arXiv:1604.03251, https://ar5iv.arxiv.org/html/1604.03251), "
        "experiments on a 2D monolayer of glass beads: below Gamma = 1 the bed stays on "
        "the floor (solid bed); with increasing Gamma (at a large enough A/d) it goes "
        "through a bouncing bed, a Leidenfrost state (a dense cluster floating on a dilute "
        "hot layer), convection rolls and a gas-like state, and the Gamma of the "
        "bouncing-to-Leidenfrost transition depends on the number of layers and on A/d. "
        "At the fixed frequency here, A/d grows in proportion to Gamma (the run line above), so "
        "Gamma and A/d change together; the runs record the intruder, not the bed's state.",
        "Schroeter, Ulrich, Kreft, Swift & Swinney (arXiv:cond-mat/0601179, "
        "https://www.arxiv-vanity.com/papers/cond-mat/0601179/), experiments and simulations "
        "of binary mixtures of one material at low air pressure, observe both the "
        "Brazil-nut effect and its reverse by varying the driving frequency and amplitude, "
        "the diameter ratio and the volumes, and explain them by void filling, "
        "sidewall-driven convection and thermal diffusion. Their beds and mixtures differ "
        "from this one (a single intruder, periodic sides, no air); what carries over is "
        "that the driving, not only the size ratio, decides whether a large particle rises.",
        NOT_FOUND_SW,
    ],
}


LITERATURE["sink"] = LITERATURE["density"]
