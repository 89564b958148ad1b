(define (problem cnd-1) (:domain cnd) (:init (p) (q)) (:goal (goal)))
