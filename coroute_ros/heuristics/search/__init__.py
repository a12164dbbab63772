"""One local search over the searches' plan form (plan_forms.SearchPlan).

engine.py holds the search state, the descent and the iterated search with their stopping rules;
moves/ holds one operator per module, each with its evaluation (a move and the timing it would
give, the plan untouched) apart from its application. polish.py and improve.py are operator
lists over this engine, each with its timer: PlanTimer (fixed recharge orders) and GroupTimer
(one UGV's stops, each first come, first served).
"""
