    <root BTCPP_format="4">
       <BehaviorTree>
          <IfThenElse>
            <RunningThenSuccess/>
            <TestA/>
            <TestB/>
          </IfThenElse>
       </BehaviorTree>
    </root>
