"""Force closure of a pair's four jaw contacts against k times the object's weight.

- contacts: find_contacts (SDF zero crossing along each jaw line, inward normals)
- grasp_map: grasp_matrix G (M, 6, 12) about the centre of mass, external_wrench
- problem: FCProblem, FCResult, FCStatus, make_problem
- solve: solve_force_closure (dispatch to reference or fast)
- reference: cvxpy + Clarabel; fast: the certified compiled path; dual: k* by a primal-dual interior-point method
  on the dual; capacity: k* by the primal barrier (the fallback); kernels: shared numba kernels

May import: simgrasp.errors, simgrasp.config, simgrasp.objects, simgrasp.grasps.
"""
