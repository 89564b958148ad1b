(define (problem cnd2-1) (:domain cnd2) (:init (q)) (:goal (goal)))
