"""The numbers the paper (Benbrik et al. 2025) publishes, in one place, for the examples and the
tests that compare with it. Lengths in um, angles in crank degrees, pressures in MPa, energies in
J (the energies in the paper's eq. 17 reading, which grows with the crank step: docs/model.md
section 5).

Where the paper gives two values for one quantity, both are kept and named: Fig. 6 (and Fig. 7's
text) gives the 12 um contact range as 385-420 deg, Fig. 8's text 395-405 deg for the same case
(elastic, cavitating).
"""

# Table 1, the smooth skirt (Omega = 0): rpm -> (h_min, crank angle of the minimum)
TABLE_1 = {600: (5.877, 395), 800: (7.887, 395), 1000: (9.736, 395), 1500: (13.843, 395),
           2000: (14.587, 480)}

# Figs. 6 and 10: contact ranges at 1000 rpm, elastic skirt with cavitation, per Omega [um]
CONTACT_RANGES = {12: (385, 420), 14: (350, 420), 16: (340, 430)}
CONTACT_RANGE_12_FIG8 = (395, 405)

# Fig. 7: the rigid skirt with contact at 12 um: its minimum film, where, and its contact range
RIGID_12 = dict(h_min=7.65, at=550, contact=(445, 560))

# Fig. 8: the elastic skirt at 12 um without cavitation: its contact range
NO_CAVITATION_12 = dict(contact=(420, 425))

# Table 2 at 1000 rpm, per Omega [um] (None: the run without contact): e_b,min and e_t,max [um]
# with their crank angles, P_c,max [MPa] with the range the table gives for it, p_h,max [MPa]
# with its angle; mu_p = 2 Omega/lambda. The table's P_c ranges (395-405, 385-415, 345-420) are
# not Fig. 10's contact ranges (385-420, 350-420, 340-430) for the same runs.
TABLE_2 = {None: dict(e_b_min=(-23.47, 375), e_t_max=(21.39, 395), p_c_max=0.0, p_h_max=(3.63, 395)),
           12: dict(e_b_min=(-22.75, 375), e_t_max=(20.51, 385), p_c_max=6.174, p_c_range=(395, 405),
                    p_h_max=(2.925, 385), mu_p=0.096),
           14: dict(e_b_min=(-22.53, 375), e_t_max=(19.42, 380), p_c_max=4.659, p_c_range=(385, 415),
                    p_h_max=(2.785, 385), mu_p=0.112),
           16: dict(e_b_min=(-19.23, 365), e_t_max=(18.25, 380), p_c_max=4.776, p_c_range=(345, 420),
                    p_h_max=(2.553, 385), mu_p=0.128)}
# Table 3 at 1000 rpm, per Omega [um]: energies in the eq. 17 reading [J], E_c/E_f [-]
TABLE_3 = {12: dict(E_c=0.054, E_h=0.1588, E_c_over_E_f=0.255),
           14: dict(E_c=0.555, E_h=0.1586, E_c_over_E_f=0.778),
           16: dict(E_c=1.126, E_h=0.1586, E_c_over_E_f=0.877)}
