    <root BTCPP_format="4">
       <BehaviorTree>
          <WhileDoElse>
            <RunningThenSuccess/>
            <TestA/>
            <TestB/>
          </WhileDoElse>
       </BehaviorTree>
    </root>
